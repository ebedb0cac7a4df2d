"""Probe: on-policy Q-learning whose greedy policy is eq. 6 itself.

Expected Sarsa(lambda) (Rummery & Niranjan 1994; van Seijen et al. 2009)
on the batched `shoot` task: the behaviour and the test policy are eq. 6 at
one fixed temperature T, and eq. 4's backup max_a' Q(s', a') is replaced
by its expectation under that policy, so Q is the value of the stochastic
policy being followed. At a stationary stochastic memoryless policy the
actions it mixes have equal Q (else moving probability between them would
pay), so eq. 6 over such a Q keeps the mixture: the orbit's alternation of
"spin" and "arc" in the blind states is a fixed point this learner can
hold, where a greedy Q-table cannot. Replacing traces, kept through every
action (on-policy), decay by lambda times the hold's discount; discounting
per control step (gamma^k for a hold of k steps).

  python -m mjsoccer.studies.boltzmann_sarsa --steps 2000000 --eval-every 250000 \
      --alpha 0.05 --gamma 0.99 --trace-lambda 0.9 --temperature 0.05 \
      [--seed 0] [--starts lem] [--time-limit 1000] [--backup expected] [--init zero]

--starts: lem (easy missions from 0.35 m, [8]), mix (half random starts, half
missions at a uniform 0.35-2 m) or random. --backup: expected (the above) or
max (eq. 4: Q(lambda) without cuts, tested greedily, eq. 5). --init: zero or
hand (the hand-written memoryless table's actions 0.5 above the rest).
Evaluations: eq. 6 at T (eq. 5 for max) on 256 fresh held-out random
starts and 128 easy missions at 0.85 m (``--eval-trials``), 1000-step
trials. The learned table is saved beside results as ``<name>.npz`` (its
``q``), which `mission_distances --table` reads.
"""

from __future__ import annotations

import io
import pathlib
import time
import types

import numpy as np

from mjsoccer import atomic
from mjsoccer.learners import exploration
from mjsoccer.learners import holding
from mjsoccer.perception import states
from mjsoccer.rollout import greedy
from mjsoccer.rollout import loop
from mjsoccer.studies import output
from mjsoccer.tasks import NUM_ACTIONS
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.tasks.vector import TrialStart
from mjsoccer.training import curriculum as curriculum_lib

N = states.N_STATES_G
STARTS = ("lem", "mix", "random")
BACKUPS = ("expected", "max")
INITS = ("zero", "hand")
RANDOM_EVAL_SEED = 9000
EASY_EVAL_SEED = 8000
EASY_EVAL_DISTANCE = 0.85


class ExpectedSarsa:
  """Expected Sarsa(lambda) over held actions, for many environments."""

  def __init__(self, num_envs, alpha, gamma, trace_lambda, temperature, backup="expected"):
    self.q = np.zeros((N, NUM_ACTIONS))
    self.backup = backup
    self.alpha, self.gamma, self.trace_lambda = alpha, gamma, trace_lambda
    self.temperature = temperature
    self.discounting = holding.DISCOUNTING_SMDP
    self.steps = 0
    self.traces = np.zeros((num_envs, N, NUM_ACTIONS))
    self.decay = np.zeros(num_envs)

  def update(self, held, next_states, terminal):
    if not len(held):
      return
    rows = self.q[next_states]
    expected = (rows.max(axis=1) if self.backup == "max" else
                (exploration.boltzmann_rows(rows, self.temperature) * rows).sum(axis=1))
    delta = held.hold_return + np.where(terminal, 0.0, held.bootstrap * expected) \
        - self.q[held.state, held.action]
    traces = self.traces[held.env] * self.decay[held.env][:, None, None]
    traces[np.arange(len(held)), held.state, held.action] = 1.0
    self.traces[held.env] = traces
    self.q += self.alpha * np.tensordot(delta, traces, axes=1)
    self.decay[held.env] = held.bootstrap * self.trace_lambda

  def end_trials(self, envs):
    self.traces[envs] = 0.0
    self.decay[envs] = 0.0


def evaluate(q, temperature, trials, seed, rng, mission_distance=None):
  """Eq. 6 at ``temperature`` on ``q`` (eq. 5 when it is 0)."""
  env = BatchedVectorEnv("shoot", min(128, trials), seed=[seed, 1], nthread=2)

  def decide(all_states, decision, ids):
    if temperature == 0:
      return exploration.greedy_actions(q[decision[ids]], rng)
    return exploration.boltzmann_actions(q[decision[ids]], temperature, rng)

  outcomes = greedy.run_common_trials(env, key="g", decide=decide, trials=trials, seed=seed,
                                      max_hold_steps=holding.DEFAULT_MAX_HOLD_STEPS,
                                      time_limit_steps=1000, mission_distance=mission_distance)
  return 100.0 * np.mean([o.success for o in outcomes])


def learn(options) -> tuple[list[dict], np.ndarray]:
  """The evaluation rows along learning, and the learned table."""
  rng = np.random.default_rng([options.seed, 11])
  env = BatchedVectorEnv("shoot", options.num_envs, seed=[options.seed, 2], nthread=2)
  temperature = options.temperature
  learner = ExpectedSarsa(env.num_envs, options.alpha, options.gamma, options.trace_lambda,
                          temperature, options.backup)
  if options.init == "hand":  # The hand-written memoryless table's action 0.5 above the rest.
    from mjsoccer.baselines import state_policy
    learner.q[:] = 1.0
    learner.q[np.arange(N), state_policy.memoryless_table()] = 1.5
  test_temperature = 0.0 if options.backup == "max" else temperature
  random_trials, easy_trials = options.eval_trials, max(1, options.eval_trials // 2)

  def evaluations(round_index):
    return dict(
        eval_rate=round(evaluate(learner.q, test_temperature, random_trials,
                                 RANDOM_EVAL_SEED + round_index, rng), 1),
        eval_085=round(evaluate(learner.q, test_temperature, easy_trials,
                                EASY_EVAL_SEED + round_index, rng, EASY_EVAL_DISTANCE), 1))
  rows = [dict(steps=0, **evaluations(0))]
  curriculum = curriculum_lib.Curriculum(distance=0.35)
  lem = types.SimpleNamespace(mission_window=20, mission_threshold=0.5, mission_step=0.25)
  counter = iter(range(10**9))
  recent = []

  def next_trial(index):
    if options.starts == "random":
      distance = None
    elif options.starts == "mix":
      distance = None if rng.random() < 0.5 else float(rng.uniform(0.35, 2.0))
    else:
      distance = curriculum.start(index, lem)
    return TrialStart(seed=[options.seed, 5, next(counter)], mission_distance=distance)

  def on_trial_end(index, outcome):
    recent.append(outcome.success)
    curriculum.record(index, outcome.success, lem)

  def decide(all_states, decision, ids):
    return exploration.boltzmann_actions(learner.q[decision[ids]], temperature, rng)

  runner = loop.TrialRunner(env, key="g", decide=decide, next_trial=next_trial,
                            on_trial_end=on_trial_end, learner=learner,
                            rewards=loop.REWARDS["shoot"],
                            max_hold_steps=holding.DEFAULT_MAX_HOLD_STEPS,
                            time_limit_steps=options.time_limit)
  start = time.monotonic()
  done = 0
  while done < options.steps:
    done += options.eval_every
    runner.run(until_steps=done)
    rows.append(dict(steps=runner.total_steps,
                     train_rate=round(100 * float(np.mean(recent)), 1) if recent else None,
                     trials=len(recent), distance=curriculum.distance,
                     **evaluations(done // options.eval_every),
                     seconds=round(time.monotonic() - start)))
    recent.clear()
  return rows, learner.q


def main(argv=None) -> int:
  parser = output.parser("boltzmann_sarsa", __doc__)
  parser.add_argument("--steps", type=int, required=True, help="control steps of learning")
  parser.add_argument("--eval-every", type=int, required=True, help="control steps between tests")
  parser.add_argument("--alpha", type=float, required=True, help="learning rate")
  parser.add_argument("--gamma", type=float, required=True, help="discount per control step")
  parser.add_argument("--trace-lambda", type=float, required=True, help="trace decay")
  parser.add_argument("--temperature", type=float, required=True,
                      help="eq. 6's temperature, of the behaviour and the test")
  parser.add_argument("--seed", type=int, default=0, help="seed of the learning and its tests")
  parser.add_argument("--starts", default="lem", choices=STARTS, help="training starts")
  parser.add_argument("--time-limit", type=int, default=1000, help="training trial steps")
  parser.add_argument("--backup", default="expected", choices=BACKUPS, help="the backed-up value")
  parser.add_argument("--init", default="zero", choices=INITS, help="the initial table")
  parser.add_argument("--num-envs", type=int, default=64, help="simulations in the batch")
  parser.add_argument("--eval-trials", type=int, default=256,
                      help="random-start test trials (half as many easy missions)")
  options = parser.parse_args(argv)
  rows, q = learn(options)
  name = f"sarsa_{options.backup}_{options.init}_{options.starts}_{options.temperature}_{options.seed}"
  buffer = io.BytesIO()
  np.savez(buffer, q=q)
  atomic.write_bytes(pathlib.Path(options.out) / f"{name}.npz", buffer.getvalue())
  output.write(options.out, dict(vars(options), rows=rows), f"{name}.json")
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
