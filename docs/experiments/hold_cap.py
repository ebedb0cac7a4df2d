"""The hand-written memoryless S^g table under other hold caps (random starts, batched).

The hold cap (how long an action is held while the state does not change) is
within the paper's specification ([8] holds an action until the state
changes); it times the blind legs of any manoeuvre round the ball.

  python docs/experiments/hold_cap.py 10,30,60 256

A deterministic table re-decides the same action when a hold is capped, so
every cap gives the same trials; measured, 46/256 random-start and 175/256
easy-mission goals at caps 10, 30 and 60 alike.
"""

import json
import sys

from mjsoccer.baselines import state_policy
from mjsoccer.stats import wilson_interval
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.rollout import greedy
from mjsoccer.studies.table_search import one_hot


def main(caps: str, trials: str) -> None:
  q = one_hot(state_policy.memoryless_table())
  for cap in (int(c) for c in caps.split(",")):
    for label, distance in (("random", None), ("easy 0.6 m", 0.6)):
      env = BatchedVectorEnv("shoot", 128, seed=[11, cap])
      result = greedy.run_greedy(env, q, key="g", trials=int(trials), seed=20260111,
                                 max_hold_steps=cap, time_limit_steps=1000,
                                 mission_distance=distance)
      interval = wilson_interval(result.goals, int(trials))
      print(json.dumps(dict(cap=cap, start=label, goals=result.goals, trials=int(trials),
                            rate=round(100 * interval.rate, 1),
                            ci95=[round(100 * interval.low, 1), round(100 * interval.high, 1)])),
            flush=True)


if __name__ == "__main__":
  main(*sys.argv[1:])
