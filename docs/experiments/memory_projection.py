"""How much of the orbit policy's skill a memoryless S^g table can keep, under
several quantiser settings (random starts, `shoot`, batched simulator).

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

  python docs/experiments/memory_projection.py default,ball_near_0.25 512 256

Prints one JSON line per (variant, policy): goals, trials, rate and Wilson
95 % interval, and for the projection the share of the orbit policy's
decisions (in won trials) that its majority action does not reproduce.
"""

import dataclasses
import json
import sys

import numpy as np

from mjsoccer import perception
from mjsoccer.baselines import shadow, state_policy
from mjsoccer.perception import quantise, states
from mjsoccer.stats import wilson_interval
from mjsoccer.tasks import NUM_ACTIONS

FIT_SEED, TEST_SEED = 20261215, 20261216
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


def _line(variant, policy, goals, trials, **extra):
  interval = wilson_interval(goals, trials)
  print(json.dumps(dict(variant=variant, policy=policy, goals=int(goals), trials=trials,
                        rate=round(100 * interval.rate, 1),
                        ci95=[round(100 * interval.low, 1), round(100 * interval.high, 1)],
                        **extra)), flush=True)


def main(variants: str, fit_trials: str, test_trials: str) -> None:
  fit, test = int(fit_trials), int(test_trials)
  for variant in variants.split(","):
    config = _config(variant)
    counts = np.zeros((states.N_STATES_G, NUM_ACTIONS))
    fit_goals = run_policy(state_policy.OrbitPolicy, config, fit, FIT_SEED, counts)
    table, unexplained = projected_table(counts)
    _line(variant, "orbit (fit placements)", fit_goals, fit)
    _line(variant, "orbit", run_policy(state_policy.OrbitPolicy, config, test, TEST_SEED), test)
    _line(variant, "memoryless (hand-written)",
          run_policy(state_policy.MemorylessPolicy, config, test, TEST_SEED), test)
    _line(variant, "projected orbit (memoryless)",
          run_policy(lambda: state_policy.MemorylessPolicy(table), config, test, TEST_SEED),
          test, decisions_not_reproduced=round(unexplained, 3),
          states_used=int((counts.sum(axis=1) > 0).sum()))


if __name__ == "__main__":
  main(*sys.argv[1:])
