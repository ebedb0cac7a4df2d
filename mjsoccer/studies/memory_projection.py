"""How much of the orbit policy's skill can a memoryless S^g table keep, under
several quantiser settings (random starts, `shoot`, batched simulator)?

The hand-written orbit policy (`state_policy.OrbitPolicy`) reads only S^g
but keeps a little memory: its orbit phase and the side it turns away to.
Its best memoryless shadow is the table that takes, in each S^g state, the
action the orbit policy took most often there in the trials it won
(`projected table`). If that shadow, fitted on one set of placements and
tested on another, falls to the memoryless tables' level while the orbit
policy keeps its rate, the memory (not the quantiser) carries the skill.
Each quantiser variant stays within the paper's section 5.1: three positions,
three sizes, three goal orientations, lost-left/right; only the thresholds
between the classes move.

  python -m mjsoccer.studies.memory_projection --variants default,ball_near_0.25 \
      --fit-trials 512 --test-trials 256

One row per (variant, policy): goals, trials, rate and Wilson 95 % interval,
and for the projection the share of the orbit policy's decisions (in won
trials) that its majority action does not reproduce.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjsoccer import cli
from mjsoccer import perception
from mjsoccer.baselines import shadow
from mjsoccer.baselines import state_policy
from mjsoccer.perception import quantise
from mjsoccer.perception import states
from mjsoccer.studies import output
from mjsoccer.tasks import NUM_ACTIONS

FIT_SEED = 20261215
TEST_SEED = 20261216
_BALL = quantise.BALL_DIAMETER_M
_GOAL = quantise.GOAL_HEIGHT_M

VARIANTS = {
    "default": {},
    # Ball "large" (close enough to push) nearer or farther than 0.35 m.
    "ball_near_0.25": dict(ball_large_from_deg=quantise.sphere_angle_deg(_BALL, 0.25)),
    "ball_near_0.50": dict(ball_large_from_deg=quantise.sphere_angle_deg(_BALL, 0.50)),
    # Goal orientation: "front" narrower or wider than the default 0.15.
    "goal_front_0.08": dict(goal_orientation_tolerance=0.08),
    "goal_front_0.30": dict(goal_orientation_tolerance=0.30),
    # Goal "large" from 1.0 m (not 0.67) and "small" beyond 1.6 m (not 1.33).
    "goal_sizes_far": dict(goal_large_from_deg=quantise.upright_angle_deg(_GOAL, 1.0),
                           goal_small_below_deg=quantise.upright_angle_deg(_GOAL, 1.6)),
}


def _config(variant: str) -> perception.PerceptionConfig:
  return perception.PerceptionConfig(
      quantiser=dataclasses.replace(quantise.QuantiserConfig(), **VARIANTS[variant]))


def run_policy(make, config, trials: int, seed: int, counts: np.ndarray | None = None,
               task: str = "shoot"):
  """Goals of fresh ``make()`` policies; adds won trials' decisions to ``counts``."""
  outcomes, decisions = shadow.play(make, trials, seed, task=task, perception_config=config,
                                    record=counts is not None)
  if counts is not None:
    counts += shadow.won_decision_counts(outcomes, decisions)
  return sum(o.success for o in outcomes)


def projected_table(counts: np.ndarray) -> tuple[np.ndarray, float]:
  """Majority action per state (hand-written table where unseen), and the
  share of counted decisions that differ from their state's majority."""
  table = state_policy.memoryless_table()
  seen = counts.sum(axis=1) > 0
  table[seen] = counts[seen].argmax(axis=1)
  total = counts.sum()
  kept = counts[np.arange(len(table)), table].sum()
  return table, float(1 - kept / total) if total else 0.0


def variant_rows(variant: str, fit_trials: int, test_trials: int) -> list[dict]:
  """The orbit policy, the hand-written table and the orbit's memoryless
  projection under quantiser ``variant``."""
  config = _config(variant)
  counts = np.zeros((states.N_STATES_G, NUM_ACTIONS))
  fit_goals = run_policy(state_policy.OrbitPolicy, config, fit_trials, FIT_SEED, counts)
  table, unexplained = projected_table(counts)

  def row(policy, goals, trials, **extra):
    return dict(variant=variant, policy=policy, **output.rate(int(goals), trials), **extra)
  return [
      row("orbit (fit placements)", fit_goals, fit_trials),
      row("orbit", run_policy(state_policy.OrbitPolicy, config, test_trials, TEST_SEED),
          test_trials),
      row("memoryless (hand-written)",
          run_policy(state_policy.MemorylessPolicy, config, test_trials, TEST_SEED), test_trials),
      row("projected orbit (memoryless)",
          run_policy(lambda: state_policy.MemorylessPolicy(table), config, test_trials, TEST_SEED),
          test_trials, decisions_not_reproduced=round(unexplained, 3),
          states_used=int((counts.sum(axis=1) > 0).sum())),
  ]


def main(argv=None) -> int:
  parser = output.parser("memory_projection", __doc__)
  parser.add_argument("--variants", default=("default",),
                      type=cli.choice_list("variant", VARIANTS),
                      help="quantiser variants, comma list of: " + ", ".join(VARIANTS))
  parser.add_argument("--fit-trials", type=int, default=512, help="orbit trials counted")
  parser.add_argument("--test-trials", type=int, default=256, help="test trials per policy")
  args = parser.parse_args(argv)
  variants = list(args.variants)
  for variant in variants:
    if variant not in VARIANTS:
      parser.error(f"unknown variant {variant!r}; choose one of: {', '.join(VARIANTS)}")
  rows = [row for variant in variants
          for row in variant_rows(variant, args.fit_trials, args.test_trials)]
  output.write(args.out, dict(fit_trials=args.fit_trials, test_trials=args.test_trials, rows=rows))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
