"""Trials: the layer between the tasks and training.

* `loop`: `TrialRunner`, the held-action trial loop over any vector env, with
  an optional learner updated as the trials run (eqs. 4-9's step);
* `episodes`: one trial on the dm_control env, step by step, for tests,
  recordings and the real robot's simulator;
* `greedy`: a table's greedy policy tested on common trials.
"""
