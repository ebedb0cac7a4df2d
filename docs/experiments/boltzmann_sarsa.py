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

  python docs/experiments/boltzmann_sarsa.py STEPS EVAL_EVERY ALPHA GAMMA LAMBDA T \
      [SEED [STARTS [TIME_LIMIT [BACKUP [INIT]]]]]

STARTS: lem (easy missions from 0.35 m, [8]), mix (half random starts, half
missions at a uniform 0.35-2 m) or random. BACKUP: expected (the above) or
max (eq. 4: Q(lambda) without cuts, tested greedily, eq. 5). INIT: zero or
hand (the hand-written memoryless table's actions 0.5 above the rest).
Evaluations: eq. 6 at T (eq. 5 for max) on 256 fresh held-out random
starts and 128 easy missions at 0.85 m, 1000-step trials.
"""

import json
import sys
import time
import types

import numpy as np

from mjsoccer.learners import exploration, holding
from mjsoccer.perception import states
from mjsoccer.tasks import NUM_ACTIONS
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.tasks.vector import TrialStart
from mjsoccer.rollout import greedy, loop
from mjsoccer.training import curriculum

N = states.N_STATES_G
REWARD = 3.0


def boltzmann(rows, temperature):
  z = np.exp((rows - rows.max(axis=1, keepdims=True)) / temperature)
  return z / z.sum(axis=1, keepdims=True)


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
                (boltzmann(rows, self.temperature) * rows).sum(axis=1))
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


def main(steps, eval_every, alpha, gamma, trace_lambda, temperature, seed="0", starts="lem",
         time_limit="1000", backup="expected", init="zero", num_envs="64"):
  steps, eval_every, seed = int(steps), int(eval_every), int(seed)
  temperature = float(temperature)
  rng = np.random.default_rng([seed, 11])
  env = BatchedVectorEnv("shoot", int(num_envs), seed=[seed, 2], nthread=2)
  learner = ExpectedSarsa(env.num_envs, float(alpha), float(gamma), float(trace_lambda),
                          temperature, backup)
  if init == "hand":  # The hand-written memoryless table's action 0.5 above the rest.
    from mjsoccer.baselines import state_policy
    learner.q[:] = 1.0
    learner.q[np.arange(N), state_policy.memoryless_table()] = 1.5
  test_temperature = 0.0 if backup == "max" else temperature
  print(json.dumps(dict(steps=0, eval_rate=round(evaluate(learner.q, test_temperature, 256, 9000,
                                                          rng), 1),
                        eval_085=round(evaluate(learner.q, test_temperature, 128, 8000, rng,
                                                0.85), 1))), flush=True)
  curriculum = curriculum.Curriculum(distance=0.35)
  lem = types.SimpleNamespace(mission_window=20, mission_threshold=0.5, mission_step=0.25)
  counter = iter(range(10**9))
  recent = []

  def next_trial(index):
    if starts == "random":
      distance = None
    elif starts == "mix":
      distance = None if rng.random() < 0.5 else float(rng.uniform(0.35, 2.0))
    else:
      distance = curriculum.start(index, lem)
    return TrialStart(seed=[seed, 5, next(counter)], mission_distance=distance)

  def on_trial_end(index, outcome):
    recent.append(outcome.success)
    curriculum.record(index, outcome.success, lem)

  def decide(all_states, decision, ids):
    return exploration.boltzmann_actions(learner.q[decision[ids]], temperature, rng)

  runner = loop.TrialRunner(env, key="g", decide=decide, next_trial=next_trial,
                            on_trial_end=on_trial_end, learner=learner,
                            rewards=loop.REWARDS["shoot"],
                            max_hold_steps=holding.DEFAULT_MAX_HOLD_STEPS,
                            time_limit_steps=int(time_limit))
  start = time.time()
  done = 0
  while done < steps:
    done += eval_every
    runner.run(until_steps=done)
    rate = evaluate(learner.q, test_temperature, 256, 9000 + done // eval_every, rng)
    rate_085 = evaluate(learner.q, test_temperature, 128, 8000 + done // eval_every, rng, 0.85)
    print(json.dumps(dict(steps=runner.total_steps, train_rate=round(100 * np.mean(recent), 1),
                          trials=len(recent), distance=curriculum.distance,
                          eval_rate=round(rate, 1), eval_085=round(rate_085, 1),
                          seconds=round(time.time() - start))), flush=True)
    recent.clear()
  np.savez(f"/tmp/sarsa_{backup}_{init}_{starts}_{temperature}_{seed}.npz", q=learner.q)


if __name__ == "__main__":
  main(*sys.argv[1:])
