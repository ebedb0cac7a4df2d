"""Does the hold cap change what the hand-written memoryless S^g table scores?

The hold cap (how long an action is held while the state does not change) is
within the paper's specification ([8] holds an action until the state
changes); it times the blind legs of any manoeuvre round the ball. The table
is tested greedily on the batched simulator in `shoot`, from random starts
and from easy missions at 0.6 m, on the same placements at every cap.

  python -m mjsoccer.studies.hold_cap --caps 10,30,60 --trials 256

A deterministic table re-decides the same action when a hold is capped, so
every cap gives the same trials; measured, 46/256 random-start and 175/256
easy-mission goals at caps 10, 30 and 60 alike.
"""

from __future__ import annotations

from mjsoccer import cli
from mjsoccer.baselines import state_policy
from mjsoccer.rollout import greedy
from mjsoccer.studies import output
from mjsoccer.studies.table_search import one_hot
from mjsoccer.tasks.batched_env import BatchedVectorEnv

SEED = 20260111
EASY_DISTANCE = 0.6
TIME_LIMIT_STEPS = 1000


def run(caps: tuple[int, ...], trials: int, num_envs: int = 128) -> list[dict]:
  """One row per cap and start distribution."""
  q = one_hot(state_policy.memoryless_table())
  rows = []
  for cap in caps:
    for start, distance in (("random", None), (f"easy {EASY_DISTANCE} m", EASY_DISTANCE)):
      env = BatchedVectorEnv("shoot", num_envs, seed=[11, cap])
      result = greedy.run_greedy(env, q, key="g", trials=trials, seed=SEED,
                                 max_hold_steps=cap, time_limit_steps=TIME_LIMIT_STEPS,
                                 mission_distance=distance)
      rows.append(dict(cap=cap, start=start, **output.rate(result.goals, trials)))
  return rows


def main(argv=None) -> int:
  parser = output.parser("hold_cap", __doc__)
  parser.add_argument("--caps", type=cli.int_list, default=(10, 30, 60),
                      help="hold caps in control steps, comma list")
  parser.add_argument("--trials", type=int, default=256, help="test trials per cap and start")
  parser.add_argument("--num-envs", type=int, default=128, help="simulations in the batch")
  args = parser.parse_args(argv)
  output.write(args.out, dict(caps=list(args.caps), trials=args.trials,
                              rows=run(args.caps, args.trials, args.num_envs)))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
