"""Training and evaluation: the paper's pipeline behind `python -m mjsoccer.train`."""
