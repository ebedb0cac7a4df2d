"""Hand-made policies that measure what the shooting task allows.

* `ground_truth`: reads the true poses; the task's ceiling with these actions.
* `state_policy`: reads only the quantised state S^g, with held actions like
  the learners; a memoryless table (what tabular Q-learning on S^g can
  express) and an orbit policy with a small memory.
* `evaluate`: their shoot rates with Wilson intervals
  (``python -m mjsoccer.baselines.evaluate --help``).
"""
