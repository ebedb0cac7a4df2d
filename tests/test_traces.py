"""Watkins' Q(lambda) on held actions: it is eq. 4 at lambda 0 and carries a
goal farther back per trial than one-step Q-learning."""

import numpy as np
import pytest
from chain_env import FORWARD
from chain_env import ChainEnv

from mjsoccer.learners import q_learning
from mjsoccer.learners import traces
from mjsoccer.rollout import loop
from mjsoccer.tasks.vector import TrialStart
from mjsoccer.training import agents


def test_lambda_zero_is_one_step_q_learning_batched():
  rng = np.random.default_rng(0)
  q0 = rng.normal(size=(6, q_learning.N_ACTIONS))
  envs = np.arange(5)
  s = np.array([0, 1, 1, 2, 1])
  a = np.array([3, 4, 4, 0, 4])  # Pair (1, 4) three times: combined like batch_update.
  ret, boot = rng.random(5), np.full(5, 0.8)
  s_next, terminal = np.array([1, 2, 3, 4, 5]), np.array([False, False, True, False, False])
  expected = q0.copy()
  q_learning.batch_update(expected, s, a, ret, boot, s_next, terminal, 0.25, "max")
  got = q0.copy()
  traces.EligibilityTraces(5, 6, q_learning.N_ACTIONS, 0.0).update(
      got, envs, s, a, ret, boot, s_next, terminal, 0.25, "max")
  np.testing.assert_allclose(got, expected)


def _chain_learner(trace_lambda):
  q = np.zeros((8, q_learning.N_ACTIONS))
  q[:, FORWARD] = 1e-9  # Greedy is FORWARD; a near-zero temperature always takes it.
  learner = agents.TabularLearner(q, alpha=0.5, gamma=0.9, backup=agents.BACKUP_MAX,
                                  discounting="decision", temperature=lambda steps: 1e-12)
  if trace_lambda is not None:
    learner.traces = traces.EligibilityTraces(1, 8, q_learning.N_ACTIONS, trace_lambda)
  return learner


def _learn_one_trial(learner, length, *, seed=0, max_hold_steps=30, time_limit_steps=50):
  """One chain trial with ``learner`` deciding and learning; its outcome."""
  outcomes = []
  rng = np.random.default_rng(seed)
  runner = loop.TrialRunner(ChainEnv(1, length=length), key="g",
                            decide=lambda s, d, ids: learner.choose(d[ids], rng, envs=ids),
                            next_trial=lambda i: TrialStart() if not outcomes else None,
                            on_trial_end=lambda i, o: outcomes.append(o),
                            max_hold_steps=max_hold_steps, time_limit_steps=time_limit_steps,
                            learner=learner, rewards=loop.REWARDS["shoot"])
  runner.run()
  assert outcomes[0].success
  return outcomes[0]


def _one_trial(learner, length=6):
  _learn_one_trial(learner, length)
  return learner.q[:6, FORWARD]


def test_q_lambda_carries_the_goal_back_to_the_start_in_one_trial():
  one_step = _one_trial(_chain_learner(None))
  with_traces = _one_trial(_chain_learner(0.9))
  # One-step Q: only the last pair before the goal learned anything.
  assert one_step[5] == pytest.approx(0.5 * 3.0, rel=1e-6)
  assert np.all(one_step[:5] < 1e-6)
  # Q(lambda): every pair of the trial, discounted by (gamma * lambda) per hold.
  np.testing.assert_allclose(with_traces[5], 1.5, rtol=1e-6)
  np.testing.assert_allclose(with_traces[:5], 1.5 * (0.9 * 0.9) ** np.arange(5, 0, -1),
                             rtol=1e-3)


def test_an_exploratory_action_cuts_the_trace():
  t = traces.EligibilityTraces(1, 4, q_learning.N_ACTIONS, 1.0)
  q = np.zeros((4, q_learning.N_ACTIONS))
  one = np.array([0])
  t.update(q, one, np.array([0]), np.array([FORWARD]), np.zeros(1), np.ones(1), np.array([1]),
           np.zeros(1, bool), 0.5, "max")
  t.note_actions(one, np.array([False]))  # The next action, in state 1, explores.
  t.update(q, one, np.array([1]), np.array([2]), np.array([3.0]), np.ones(1), np.array([2]),
           np.array([True]), 0.5, "max")
  assert q[1, 2] == pytest.approx(1.5)
  assert q[0, FORWARD] == 0.0  # Cut: no credit through the exploratory action.


def test_trial_end_forgets_the_traces():
  t = traces.EligibilityTraces(2, 4, q_learning.N_ACTIONS, 1.0)
  q = np.zeros((4, q_learning.N_ACTIONS))
  t.update(q, np.array([0, 1]), np.array([0, 0]), np.array([1, 1]), np.zeros(2), np.ones(2),
           np.array([1, 1]), np.zeros(2, bool), 0.5, "max")
  t.end_trials(np.array([0]))
  assert not t.values[0].any() and t.values[1].any()


def test_bad_lambda_is_refused():
  with pytest.raises(ValueError, match="lambda"):
    traces.EligibilityTraces(1, 2, 9, 1.5)


def test_naive_traces_are_not_cut_by_exploration():
  t = traces.EligibilityTraces(1, 4, q_learning.N_ACTIONS, 1.0, cut=False)
  q = np.zeros((4, q_learning.N_ACTIONS))
  one = np.array([0])
  t.update(q, one, np.array([0]), np.array([FORWARD]), np.zeros(1), np.ones(1), np.array([1]),
           np.zeros(1, bool), 0.5, "max")
  t.note_actions(one, np.array([False]))
  t.update(q, one, np.array([1]), np.array([2]), np.array([3.0]), np.ones(1), np.array([2]),
           np.array([True]), 0.5, "max")
  assert q[0, FORWARD] == pytest.approx(1.5)


def test_optimistic_values_make_a_greedy_learner_try_every_action_once():
  """Optimistic initial values (--qg-initial-value): each tried action that leads
  nowhere falls below the untried ones, so a greedy learner finds FORWARD in at
  most 9 decisions per cell of the chain."""
  length = 4
  q = np.full((8, q_learning.N_ACTIONS), 3.0)
  learner = agents.TabularLearner(q, alpha=0.5, gamma=0.9, backup=agents.BACKUP_MAX,
                                  discounting="decision", temperature=lambda steps: 1e-12)
  outcome = _learn_one_trial(learner, length, seed=1, max_hold_steps=2, time_limit_steps=1000)
  assert outcome.decisions <= q_learning.N_ACTIONS * length
