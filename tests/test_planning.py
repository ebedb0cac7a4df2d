"""Tests of the held-action model and its value iteration on hand-made models."""

import numpy as np
import pytest

from mjsoccer.learners import planning

# A chain 0 -> 1 -> 2 -> goal (state 3, terminal). SHORT moves one state on in
# one control step; from state 0, LONG reaches the goal in one hold of
# LONG_HOLD steps. Both score GOAL_REWARD on the last step.
START, MIDDLE, LAST, GOAL = 0, 1, 2, 3
SHORT, LONG, LUCKY = 0, 1, 2
LONG_HOLD = 10
GOAL_REWARD = 3.0


def _chain(n_repeats=1) -> planning.HeldActionModel:
  model = planning.HeldActionModel(n_states=4, n_actions=3)
  for _ in range(n_repeats):
    model.add(states=[START, MIDDLE, LAST, START],
              actions=[SHORT, SHORT, SHORT, LONG],
              next_states=[MIDDLE, LAST, GOAL, GOAL],
              holds=[1, 1, 1, LONG_HOLD],
              rewards=[0.0, 0.0, GOAL_REWARD, GOAL_REWARD],
              terminals=[False, False, True, True])
  return model


def test_smdp_discounting_prefers_three_short_holds_to_one_long_one():
  gamma = 0.9
  q = planning.value_iteration(_chain(), gamma, discounting="smdp")
  # Short path: 3 steps, the reward on the third: gamma^2 * 3 from the start.
  assert q[LAST, SHORT] == pytest.approx(GOAL_REWARD)
  assert q[MIDDLE, SHORT] == pytest.approx(gamma * GOAL_REWARD)
  assert q[START, SHORT] == pytest.approx(gamma**2 * GOAL_REWARD)
  # Long hold: the reward on its 10th step, gamma^9 * 3 = 1.16 < 2.43.
  assert q[START, LONG] == pytest.approx(gamma**(LONG_HOLD - 1) * GOAL_REWARD)
  policy = planning.greedy_policy(q[:GOAL], np.random.default_rng(0))
  assert policy[START] == SHORT


def test_decision_discounting_prefers_the_single_long_hold():
  gamma = 0.9
  q = planning.value_iteration(_chain(), gamma, discounting="decision")
  # One decision per hold: the long hold is one decision from the goal.
  assert q[START, LONG] == pytest.approx(GOAL_REWARD)
  assert q[START, SHORT] == pytest.approx(gamma**2 * GOAL_REWARD)
  assert planning.greedy_policy(q, np.random.default_rng(0))[START] == LONG


def test_outcomes_are_weighted_by_their_counts():
  model = planning.HeldActionModel(n_states=3, n_actions=1)
  # From 0: three times to the terminal reward, once back to 0 (no reward).
  model.add([0, 0, 0, 0], [0, 0, 0, 0], [1, 1, 1, 0], [1, 1, 1, 1],
            [1.0, 1.0, 1.0, 0.0], [True, True, True, False])
  q = planning.value_iteration(model, 0.5, discounting="decision")
  # Q = 0.75 * 1 + 0.25 * 0.5 * Q  =>  Q = 0.75 / 0.875.
  assert q[0, 0] == pytest.approx(0.75 / 0.875)
  assert model.pair_counts()[0, 0] == 4
  assert model.n_decisions == 4
  assert sorted(model.outcomes["count"].tolist()) == [1, 3]


def test_a_truncated_hold_bootstraps_and_a_terminal_one_does_not():
  model = planning.HeldActionModel(n_states=2, n_actions=1)
  model.add([0, 1], [0, 0], [1, 1], [2, 1], [0.0, 1.0], [False, True])
  q = planning.value_iteration(model, 0.5, discounting="smdp")
  assert q[1, 0] == pytest.approx(1.0)  # terminal: reward only
  assert q[0, 0] == pytest.approx(0.5**2 * 1.0)  # truncation: gamma^k * V(1)


def test_pairs_rarer_than_min_count_take_the_unseen_value():
  model = _chain(n_repeats=2)
  # A single lucky shot from the start: one decision, reward 100.
  model.add(START, LUCKY, GOAL, 1, 100.0, True)
  trusting = planning.value_iteration(model, 0.9, min_count=1)
  assert trusting[START, LUCKY] == pytest.approx(100.0)
  careful = planning.value_iteration(model, 0.9, min_count=2)
  assert careful[START, LUCKY] == 0.0  # DEFAULT_UNSEEN_VALUE
  assert careful[START, SHORT] == pytest.approx(trusting[START, SHORT])
  # Never-seen pairs also take the unseen value, and count in the max of the
  # states before them: an optimistic default pulls the chain up.
  optimistic = planning.value_iteration(model, 0.9, min_count=2, unseen_value=5.0)
  assert optimistic[LAST, LONG] == 5.0
  assert optimistic[MIDDLE, SHORT] == pytest.approx(0.9 * 5.0)


def test_vectorised_add_counts_like_one_decision_at_a_time():
  rng = np.random.default_rng(1)
  columns = (rng.integers(5, size=200), rng.integers(9, size=200), rng.integers(5, size=200),
             rng.integers(1, 4, size=200), rng.choice([0.0, 3.0], size=200),
             rng.random(200) < 0.1)
  together = planning.HeldActionModel(5)
  together.add(*columns)
  one_by_one = planning.HeldActionModel(5)
  for row in zip(*columns):
    one_by_one.add(*row)
  np.testing.assert_array_equal(together.pair_counts(), one_by_one.pair_counts())
  np.testing.assert_allclose(planning.value_iteration(together, 0.8),
                             planning.value_iteration(one_by_one, 0.8))


def test_add_rejects_bad_decisions():
  model = planning.HeldActionModel(n_states=4, n_actions=3)
  with pytest.raises(ValueError, match="state 7 out of range"):
    model.add(7, 0, 0, 1, 0.0, False)
  with pytest.raises(ValueError, match="hold lengths must be >= 1"):
    model.add(0, 0, 0, 0, 0.0, False)
  with pytest.raises(ValueError, match="one length"):
    model.add([0, 1], [0], [0], [1], [0.0], [False])


def test_value_iteration_checks_its_arguments_and_convergence():
  with pytest.raises(ValueError, match="unknown discounting mode"):
    planning.value_iteration(_chain(), 0.9, discounting="per-step")
  with pytest.raises(ValueError, match="gamma"):
    planning.value_iteration(_chain(), 1.0)
  with pytest.raises(RuntimeError, match="did not converge"):
    planning.value_iteration(_chain(), 0.9, tol=1e-12, max_iterations=1)


def test_greedy_policy_breaks_ties_at_random_among_the_best():
  q = np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 2.0]])
  rng = np.random.default_rng(0)
  picks = np.array([planning.greedy_policy(q, rng) for _ in range(200)])
  assert set(picks[:, 0]) == {0, 1}
  assert set(picks[:, 1]) == {2}
