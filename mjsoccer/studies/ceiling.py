"""What the paper's states and actions allow: the ceiling of a tabular S^g policy.

From logged held-action transitions of the shoot task, estimate the semi-MDP
model over S^g (for each (s, a): the distribution of (s', hold length,
reward)), solve it by value iteration (`mjsoccer.learners.planning`), and test
its greedy policy from random starts. No tabular learner on S^g can do much
better than the best policy of its own experience's model, so this bounds
what learning can reach with these states, actions and holds.

Random behaviour is a weak estimate (it never orbits the ball), so the
ceiling is iterated: round 0 collects with uniformly random held actions,
round k with the greedy policy of round k-1 plus epsilon-random actions; the
model keeps every round's data and is solved again. Collection runs on the
batched, render-free simulator; each round's policy is tested both there and
on the rendered camera, on the same placements.

  python -m mjsoccer.studies.ceiling --work runs/ceiling --rounds 4 --steps-per-round 2500000
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import json
import multiprocessing
import pathlib
import sys
import time

import numpy as np

from mjsoccer import cli
from mjsoccer import files
from mjsoccer.learners import exploration
from mjsoccer.learners import holding
from mjsoccer.learners import planning
from mjsoccer.perception import states
from mjsoccer.rollout import greedy
from mjsoccer.rollout import loop
from mjsoccer.studies import output
from mjsoccer.tasks import NUM_ACTIONS
from mjsoccer.tasks.vector import TrialStart

_arg = cli.arg


@dataclasses.dataclass(frozen=True)
class CeilingArgs:
  """Everything a ceiling study depends on."""
  work: str = _arg("runs/ceiling", "working folder: models, tables, ceiling.json (rerun to resume)")
  out: str = _arg(output.report_dir("ceiling"), output.REPORT_HELP)
  rounds: int = _arg(4, "collection rounds (round 0: random behaviour)")
  steps_per_round: int = _arg(2_500_000, "control steps collected per round, all workers")
  workers: int = _arg(2, "collection processes")
  num_envs: int = _arg(128, "simulations per batch")
  epsilon: float = _arg(0.3, "random actions among the greedy ones, rounds >= 1")
  teacher: str = _arg("none", "round 0's behaviour: 'none' (uniformly random held actions) or "
                              "'memoryless' (the hand-written S^g table of "
                              "mjsoccer.baselines.state_policy, with epsilon random actions)")
  mission_fraction: float = _arg(0.5, "collection trials that start from easy missions (at a "
                                      "random distance up to 2 m); the rest start anywhere")
  gamma: float = _arg(0.99, "discount of the solved model")
  discounting: str = _arg("smdp", "'smdp' (gamma per control step) or 'decision'")
  min_count: int = _arg(3, "(s, a) pairs seen fewer times count as unknown")
  max_hold_steps: int = _arg(holding.DEFAULT_MAX_HOLD_STEPS, "cap on a hold")
  collect_time_limit_steps: int = _arg(400, "control steps per collection trial")
  test_time_limit_steps: int = _arg(1000, "control steps per test trial")
  batched_test_trials: int = _arg(500, "test trials on the batched simulator per round")
  rendered_test_trials: int = _arg(100, "test trials on the rendered camera per round")
  seed: int = _arg(0, "seed of collection and tests")

  def to_json(self) -> dict:
    return dataclasses.asdict(self)


class _TransitionLog:
  """A stand-in learner that only records the runner's held transitions."""

  def __init__(self, model: planning.HeldActionModel):
    self.model = model
    self.gamma = 0.0
    self.discounting = holding.DISCOUNTING_DECISION  # hold_return is then the plain sum.
    self.steps = 0

  def update(self, held, next_states, terminal) -> None:
    self.model.add(held.state, held.action, next_states, held.steps, held.hold_return, terminal)


def collect(args: CeilingArgs, q: np.ndarray | None, steps: int, seed) -> planning.HeldActionModel:
  """Logs ``steps`` control steps in the batched shoot task.

  Behaviour: uniformly random held actions when ``q`` is None, else greedy
  on ``q`` with ``args.epsilon`` random actions.
  """
  from mjsoccer.tasks.batched_env import BatchedVectorEnv
  env = BatchedVectorEnv("shoot", args.num_envs, seed=[seed, 1])
  rng = np.random.default_rng([seed, 2])
  model = planning.HeldActionModel(states.N_STATES_G, NUM_ACTIONS)

  def decide(all_states, decision, ids):
    random_actions = rng.integers(NUM_ACTIONS, size=ids.size)
    if q is None:
      return random_actions
    chosen = exploration.greedy_actions(q[decision[ids]], rng)
    return np.where(rng.random(ids.size) < args.epsilon, random_actions, chosen)

  def next_trial(index):
    mission = rng.random() < args.mission_fraction
    return TrialStart(mission_distance=float(rng.uniform(0.35, 2.0)) if mission else None)

  runner = loop.TrialRunner(env, key="g", decide=decide, next_trial=next_trial,
                            on_trial_end=lambda index, outcome: None,
                            max_hold_steps=args.max_hold_steps,
                            time_limit_steps=args.collect_time_limit_steps,
                            learner=_TransitionLog(model), rewards=loop.REWARDS["shoot"])
  runner.run(budget=steps)
  return model


def _collect_job(args_json: dict, q, steps: int, seed) -> dict:
  return collect(CeilingArgs(**args_json), q, steps, seed).outcomes


def _merge(model: planning.HeldActionModel, outcomes: dict) -> None:
  """Adds another model's counted outcomes to ``model``."""
  repeat = outcomes["count"]
  model.add(*(np.repeat(outcomes[name], repeat)
              for name in ("state", "action", "next_state", "hold", "reward", "terminal")))


def _model_figures(model: planning.HeldActionModel, min_count: int) -> dict:
  outcomes = model.outcomes
  counts = model.pair_counts()
  return dict(steps=int((outcomes["hold"] * outcomes["count"]).sum()),
              decisions=model.n_decisions,
              goals=int(outcomes["count"][outcomes["reward"] > 0].sum()),
              states_seen=int((counts.sum(axis=1) > 0).sum()),
              pairs_seen=int((counts >= min_count).sum()))


def test_policy(args: CeilingArgs, q: np.ndarray) -> dict:
  """Greedy shoot rate of ``q`` from random starts, batched and rendered."""
  return greedy.shoot_rates_from_random_starts(
      q, seed=args.seed + 1_000_003, num_envs=args.num_envs,
      batched_trials=args.batched_test_trials, rendered_trials=args.rendered_test_trials,
      max_hold_steps=args.max_hold_steps, time_limit_steps=args.test_time_limit_steps)


def run(args: CeilingArgs, echo=sys.stderr) -> dict:
  """Every round: collect, solve, test; writes ``ceiling.json`` and the models."""
  out = pathlib.Path(args.work)
  out.mkdir(parents=True, exist_ok=True)
  model = planning.HeldActionModel(states.N_STATES_G, NUM_ACTIONS)
  q = None
  rounds = []
  if args.teacher not in ("none", "memoryless"):
    raise ValueError(f"unknown teacher {args.teacher!r}; choose one of: none, memoryless")
  if (out / "ceiling.json").exists():  # Resume after the last finished round.
    saved = files.read_json(out / "ceiling.json")
    differing = {k for k in args.to_json() if k not in ("rounds", "work", "out")
                 and saved["args"].get(k) != args.to_json()[k]}
    if differing:
      raise ValueError(f"{out} holds a study with other arguments ({', '.join(sorted(differing))}"
                       "); use another --work")
    rounds = saved["rounds"][:args.rounds]
    if rounds:
      last = rounds[-1]["round"]
      _merge(model, dict(np.load(out / f"model_round{last}.npz")))
      q = np.load(out / f"q_round{last}.npz")["q"]
  files.write_json_atomic(out / "args.json", args.to_json())
  context = multiprocessing.get_context("spawn")
  for round_index in range(len(rounds), args.rounds):
    start = time.monotonic()
    behaviour_q = q
    if round_index == 0 and args.teacher == "memoryless":
      from mjsoccer.baselines import state_policy
      behaviour_q = np.zeros((states.N_STATES_G, NUM_ACTIONS))
      behaviour_q[np.arange(states.N_STATES_G), state_policy.memoryless_table()] = 1.0
    share = -(-args.steps_per_round // args.workers)
    with concurrent.futures.ProcessPoolExecutor(args.workers, mp_context=context) as pool:
      jobs = [pool.submit(_collect_job, args.to_json(), behaviour_q, share,
                          [args.seed, round_index, w])
              for w in range(args.workers)]
      for job in jobs:
        _merge(model, job.result())
    collected_s = time.monotonic() - start
    q = planning.value_iteration(model, gamma=args.gamma, discounting=args.discounting,
                                 min_count=args.min_count)
    tested = test_policy(args, q)
    if round_index > 0:
      behaviour = f"greedy(round {round_index - 1}) + {args.epsilon} random"
    elif args.teacher == "none":
      behaviour = "random"
    else:
      behaviour = f"hand-written memoryless table + {args.epsilon} random"
    entry = dict(round=round_index, behaviour=behaviour,
                 model=_model_figures(model, args.min_count), collect_s=round(collected_s, 1),
                 test=tested)
    rounds.append(entry)
    print(json.dumps(entry), file=echo, flush=True)
    files.write_npz_atomic(out / f"model_round{round_index}.npz", **model.outcomes)
    files.write_npz_atomic(out / f"q_round{round_index}.npz", q=q)
    files.write_json_atomic(out / "ceiling.json", dict(args=args.to_json(), rounds=rounds))
  output.write(args.out, dict(args=args.to_json(), rounds=rounds))
  return dict(args=args.to_json(), rounds=rounds)


def main(argv=None) -> int:
  run(cli.parse_scalar_args(CeilingArgs, "python -m mjsoccer.studies.ceiling", __doc__, argv))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
