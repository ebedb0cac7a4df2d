"""Greedy improvement from the Monte-Carlo returns of mc_collect.py, against the table itself.

  python docs/experiments/mc_test.py runs/mc0.npz runs/mc1.npz   # 500 batched random-start trials each
"""
import json, sys
import numpy as np
from mjsoccer.baselines import state_policy
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.rollout import greedy
MIN_COUNT = 20
sums = sum(np.load(f)["sums"] for f in sys.argv[1:]); counts = sum(np.load(f)["counts"] for f in sys.argv[1:])
table = state_policy.memoryless_table()
teacher = np.zeros((319, 9)); teacher[np.arange(319), table] = 1.0
mc = np.where(counts >= MIN_COUNT, sums / np.maximum(counts, 1), -np.inf)
improved_actions = np.where(np.isfinite(mc).any(axis=1), mc.argmax(axis=1), table)
improved = np.zeros((319, 9)); improved[np.arange(319), improved_actions] = 1.0
common = dict(key="g", trials=500, seed=1, max_hold_steps=30, time_limit_steps=1000)
for name, q in (("teacher", teacher), ("mc_improved", improved)):
  r = greedy.run_greedy(BatchedVectorEnv("shoot", 128, seed=0), q, **common)
  print(name, json.dumps(r.summary()), "changed states:", int((improved_actions != table).sum()))
