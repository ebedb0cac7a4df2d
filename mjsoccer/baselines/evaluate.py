"""Shoot rates of the baseline policies, with Wilson 95 % intervals.

  python -m mjsoccer.baselines.evaluate --policy state --task shoot --trials 100

Trial ``t`` is placed by seed ``[seed, t]``, so every policy meets the same
placements. Prints JSON: the shoot rate and its interval, the mean steps to a
goal, and the fraction of failed trials' steps with the ball seen and the goal
lost. ``--trace N`` prints the decisions (state label and action) of the
first N failed trials to stderr.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import typing

import numpy as np

from mjsoccer import cli
from mjsoccer import tasks
from mjsoccer.baselines import ground_truth
from mjsoccer.baselines import shadow
from mjsoccer.baselines import state_policy
from mjsoccer.checks import check_choice
from mjsoccer.learners import holding
from mjsoccer.perception import states
from mjsoccer.rollout import episodes
from mjsoccer.stats import wilson_interval

POLICIES = ("ground_truth", "state", "state_stochastic", "state_memoryless")
EVALUATED_TASKS = ("shoot", "shoot_avoid")
_arg = cli.arg


@dataclasses.dataclass(frozen=True)
class EvaluateArgs:
  """What one evaluation runs."""
  policy: str = _arg("state", "ground_truth (true poses, every step), state (S^g with "
                              "an orbit memory), state_stochastic (the orbit's memoryless "
                              "stochastic shadow) or state_memoryless (a pure S^g table)")
  task: str = _arg("shoot", "shoot or shoot_avoid (the enemy is ignored)")
  trials: int = _arg(100, "trials, one placement seed each")
  mission_distance: float | None = _arg(None, "easy missions: the ball within this "
                                              "distance (m) of the goal; none: random starts")
  seed: int = _arg(0, "trial t is placed by seed [seed, t]")
  time_limit_steps: int = _arg(1000, "control steps per trial")
  state_source: str = _arg("rendered", "rendered (camera image) or projected (no "
                                       "rendering, faster; for iteration)")
  trace: int = _arg(0, "print the decisions of this many failed trials to stderr")

  def __post_init__(self):
    check_choice("policy", self.policy, POLICIES)
    check_choice("task", self.task, EVALUATED_TASKS)
    if self.trials < 1:
      raise ValueError(f"trials={self.trials} must be >= 1")


@dataclasses.dataclass
class _TrialLog:
  """Per-step counts and decisions of one trial."""
  ball_seen_goal_lost: int = 0
  decisions: list = dataclasses.field(default_factory=list)

  def on_step(self, info: episodes.StepInfo) -> None:
    ball, goal = states.decode_g(int(info.observation["state_g"]))
    self.ball_seen_goal_lost += (ball < states.N_BALL_VISIBLE
                                 and goal >= states.N_GOAL_VISIBLE)
    if not self.decisions or self.decisions[-1][1:] != (info.decision_state, info.action):
      self.decisions.append((info.step, info.decision_state, info.action))


def state_policy_maker(policy_name: str):
  """rng -> a fresh policy on S^g: "state" (the orbit policy), "state_stochastic"
  (its shadow, drawing from rng; the shipped table is loaded once here) or
  "state_memoryless"."""
  if policy_name == "state_stochastic":
    probabilities = shadow.load_shadow()
    return lambda rng: shadow.ShadowPolicy(probabilities, rng)
  make = {"state": state_policy.OrbitPolicy,
          "state_memoryless": state_policy.MemorylessPolicy}[policy_name]
  return lambda rng: make()


def make_decider(policy_name: str, env, max_hold_steps: int = holding.DEFAULT_MAX_HOLD_STEPS,
                 rng_seed=0):
  """(reset, choose, max_hold_steps) of a policy of `POLICIES` in ``env``.

  The ground-truth controller decides every step (holds of 1) from
  ``env.physics``; the state policies see the decision state S^g only (the
  stochastic one draws from a generator seeded ``rng_seed``).
  """
  check_choice("policy", policy_name, POLICIES)
  if policy_name == "ground_truth":
    controller = ground_truth.GroundTruthController()
    return (lambda: None), (lambda observation, state: controller(env.physics)), 1
  policy = state_policy_maker(policy_name)(np.random.default_rng(rng_seed))
  return policy.reset, (lambda observation, state: policy(state)), max_hold_steps


def evaluate(args: EvaluateArgs, trace_to=sys.stderr) -> dict:
  """Runs the trials; returns the figures printed as JSON."""
  env = tasks.load(args.task, seed=[args.seed, 0], time_limit_steps=args.time_limit_steps,
                   mission_distance=args.mission_distance, state_source=args.state_source)
  reset, choose, max_hold_steps = make_decider(args.policy, env, rng_seed=[args.seed, 9])
  successes, goal_steps = 0, []
  failed_steps = failed_blind_goal = traced = 0
  for trial in range(args.trials):
    env.task.reseed([args.seed, trial])  # As tasks.load(seed=[seed, trial]) does.
    reset()
    log = _TrialLog()
    outcome = episodes.run_trial(env, key="g", choose=choose,
                                 max_hold_steps=max_hold_steps, on_step=log.on_step)
    if outcome.success:
      successes += 1
      goal_steps.append(outcome.steps)
      continue
    failed_steps += outcome.steps
    failed_blind_goal += log.ball_seen_goal_lost
    if traced < args.trace:
      traced += 1
      print(f"# failed trial {trial}", file=trace_to)
      for step, state, action in log.decisions:
        print(f"{step:5d} {states.state_label('g', state):45s} "
              f"{tasks.action_label(action)}", file=trace_to)
  interval = wilson_interval(successes, args.trials)
  return dict(
      args=dataclasses.asdict(args), successes=successes, shoot_rate=interval.rate,
      interval_95=[interval.low, interval.high],
      mean_steps_to_shoot=float(np.mean(goal_steps)) if goal_steps else None,
      failed_steps_ball_seen_goal_lost=(failed_blind_goal / failed_steps
                                        if failed_steps else None))


def _parse(text: str, hint, name: str):
  if text.lower() == "none" and type(None) in typing.get_args(hint):
    return None
  kind = next((t for t in (int, float, str) if t is hint or t in typing.get_args(hint)), str)
  try:
    return kind(text)
  except ValueError:
    raise ValueError(f"--{name.replace('_', '-')} {text!r} is not a {kind.__name__}") from None


def parse_args(argv=None) -> EvaluateArgs:
  parser = cli.Parser(prog="python -m mjsoccer.baselines.evaluate",
                      description=__doc__.splitlines()[0])
  hints = typing.get_type_hints(EvaluateArgs)
  for field in dataclasses.fields(EvaluateArgs):
    parser.add_argument("--" + field.name.replace("_", "-"), dest=field.name,
                        default=argparse.SUPPRESS, metavar=field.name.upper(),
                        help=cli.help_text(field, field.default))
  given = vars(parser.parse_args(argv))
  try:
    return EvaluateArgs(**{name: _parse(text, hints[name], name)
                           for name, text in given.items()})
  except ValueError as error:
    parser.error(str(error))


def main(argv=None) -> None:
  print(json.dumps(evaluate(parse_args(argv)), indent=2))


if __name__ == "__main__":
  main()
