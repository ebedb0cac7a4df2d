"""Deep-RL reference agents on the same camera, at the same budget.

`python -m mjsoccer.deeprl` trains one Stable-Baselines3 agent (PPO,
RecurrentPPO or DQN) on the batched simulator through `mjsoccer.adapters`,
for each seed, and tests it deterministically on Table 1's placements: a run
folder with results.json in `mjsoccer.train`'s layout. Needs the ``[deep]``
extra (PyTorch, Stable-Baselines3, sb3-contrib).
"""
