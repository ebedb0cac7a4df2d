"""Tests of eqs. 4-9, Boltzmann exploration, schedules and held actions."""

import math

import numpy as np
import pytest

from mjsoccer import paper
from mjsoccer.learners import exploration
from mjsoccer.learners import holding
from mjsoccer.learners import q_learning
from mjsoccer.training import config
from mjsoccer.training import factories


def _table(n_states=3):
  return np.zeros((n_states, q_learning.N_ACTIONS))


# Eq. 4 -----------------------------------------------------------------------


def _update(q, s, a, rewards, s_next, terminal, alpha, gamma, backup, discounting="decision"):
  """One held transition through the run's update (`batch_update`)."""
  q_learning.batch_update(
      q, np.array([s]), np.array([a]),
      np.array([holding.hold_return(rewards, gamma, discounting)]),
      np.array([holding.bootstrap_factor(gamma, len(rewards), discounting)]),
      np.array([s_next]), np.array([terminal]), alpha, backup)


def test_goal_directed_update_matches_hand_computation():
  q = _table()
  q[1, :3] = [0.0, 1.0, 2.0]  # max Q(s'=1, .) = 2
  q[0, 2] = 1.0
  _update(q, 0, 2, (1.0,), 1, False, alpha=0.5, gamma=0.8, backup="max")
  # target = 1 + 0.8 * 2 = 2.6; Q = 0.5 * 1 + 0.5 * 2.6 = 1.8
  assert q[0, 2] == pytest.approx(1.8, abs=1e-12)
  expected = _table()
  expected[1, :3] = [0.0, 1.0, 2.0]
  expected[0, 2] = 1.8
  np.testing.assert_allclose(q, expected, atol=1e-12)  # nothing else changed


def test_goal_directed_terminal_transition_does_not_bootstrap():
  q = _table()
  q[1, :] = 2.0
  q[0, 2] = 1.0
  _update(q, 0, 2, (3.0,), 1, True, alpha=0.5, gamma=0.8, backup="max")
  # target = 3 (no bootstrap); Q = 0.5 * 1 + 0.5 * 3 = 2
  assert q[0, 2] == pytest.approx(2.0, abs=1e-12)


# Eq. 7 -----------------------------------------------------------------------


def test_reflexive_update_uses_min_backup():
  q = _table()
  q[1, :3] = [-1.0, -0.5, 0.0]  # min Q^r(s'=1, .) = -1
  _update(q, 0, 4, (0.0,), 1, False, alpha=0.5, gamma=0.1, backup="min")
  # target = 0 + 0.1 * -1 = -0.1; Q = 0.5 * 0 + 0.5 * -0.1 = -0.05
  assert q[0, 4] == pytest.approx(-0.05, abs=1e-12)
  q[2, 3] = -0.2
  _update(q, 2, 3, (-1.0,), 1, False, alpha=0.5, gamma=0.1, backup="min")
  # target = -1 + 0.1 * -1 = -1.1; Q = 0.5 * -0.2 + 0.5 * -1.1 = -0.65
  assert q[2, 3] == pytest.approx(-0.65, abs=1e-12)


def test_reflexive_terminal_transition_does_not_bootstrap():
  q = _table()
  q[1, :] = -1.0
  _update(q, 0, 0, (-1.0,), 1, True, alpha=0.25, gamma=0.1, backup="min")
  assert q[0, 0] == pytest.approx(-0.25, abs=1e-12)  # 0.25 * -1


# Held actions: decision vs semi-MDP discounting ------------------------------


def test_three_step_hold_decision_versus_smdp():
  rewards = (1.0, 0.0, 2.0)
  assert holding.hold_return(rewards, 0.5, "decision") == pytest.approx(3.0)
  assert holding.hold_return(rewards, 0.5, "smdp") == pytest.approx(1.5)
  assert holding.bootstrap_factor(0.5, 3, "decision") == pytest.approx(0.5)
  assert holding.bootstrap_factor(0.5, 3, "smdp") == pytest.approx(0.125)
  for mode, expected in (("decision", 5.0), ("smdp", 2.0)):
    q = _table()
    q[1, 0] = 4.0
    _update(q, 0, 0, rewards, 1, False, alpha=1.0, gamma=0.5, backup="max", discounting=mode)
    # decision: 3 + 0.5 * 4 = 5; smdp: 1 + 0.5 * 0 + 0.25 * 2 + 0.125 * 4 = 2
    assert q[0, 0] == pytest.approx(expected, abs=1e-12), mode


def test_the_runs_discounting_is_the_one_the_holding_docs_describe():
  """Q^g (and learn, scratch) discount per control step, Q^r once per decision."""
  args = config.TrainArgs()
  assert (args.qg_discounting, args.qg_gamma) == (holding.GOAL_DIRECTED_DISCOUNTING, 0.8)
  assert (args.qr_discounting, args.qr_gamma) == (holding.REFLEXIVE_DISCOUNTING, 0.1)
  assert (holding.GOAL_DIRECTED_DISCOUNTING, holding.REFLEXIVE_DISCOUNTING) == ("smdp", "decision")
  for mode, name in (("smdp", "GOAL_DIRECTED_DISCOUNTING"), ("decision", "REFLEXIVE_DISCOUNTING")):
    assert f'``"{mode}"``, the run\'s' in holding.__doc__ and f"(`{name}`)" in holding.__doc__
  rows = {"qg": 319, "qr": 11, "learn": 3770, "scratch": 3770}
  learners = {name: factories.make_learner(args, name, np.zeros((n, 9)), np.random.default_rng(0))
              for name, n in rows.items()}
  assert {name: (learner.discounting, learner.gamma) for name, learner in learners.items()} == {
      "qg": ("smdp", 0.8), "learn": ("smdp", 0.8), "scratch": ("smdp", 0.8),
      "qr": ("decision", 0.1)}


def test_unknown_discounting_mode_is_refused():
  with pytest.raises(ValueError, match="choose one of: decision, smdp"):
    holding.hold_return((1.0,), 0.5, "per_step")


@pytest.mark.parametrize("bad, message", [
    (dict(gamma=1.0), "gamma"), (dict(gamma=-0.1), "gamma"), (dict(rewards=()), "at least one")])
def test_a_hold_with_bad_arguments_is_refused(bad, message):
  args = dict(rewards=(0.0,), gamma=0.8, mode="decision")
  args.update(bad)
  with pytest.raises(ValueError, match=message):
    holding.hold_return(**args)


def test_a_table_that_is_not_float64_is_refused():
  with pytest.raises(ValueError, match="float64"):
    q_learning.check_qtable(np.zeros((3, 9), np.float32))


# Eqs. 5, 8-9: greedy choices with random ties --------------------------------


def test_greedy_action_breaks_ties_at_random_and_reproducibly():
  q_row = np.array([0.0, 5.0, 5.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
  picks = [q_learning.greedy_action(q_row, np.random.default_rng(seed))
           for seed in range(200)]
  assert set(picks) == {1, 2}
  rng_a, rng_b = np.random.default_rng(7), np.random.default_rng(7)
  seq_a = [q_learning.greedy_action(q_row, rng_a) for _ in range(50)]
  seq_b = [q_learning.greedy_action(q_row, rng_b) for _ in range(50)]
  assert seq_a == seq_b


def test_greedy_action_unique_maximum():
  q_row = np.zeros(9)
  q_row[6] = 0.1
  assert q_learning.greedy_action(q_row, np.random.default_rng(0)) == 6


def test_reflexive_learning_action_is_argmin_with_random_ties():
  q_row = np.array([-1.0, 0.0, -1.0, -0.5, 0.0, 0.0, 0.0, 0.0, 0.0])
  rng = np.random.default_rng(3)
  picks = {q_learning.reflexive_learning_action(q_row, rng) for _ in range(200)}
  assert picks == {0, 2}


def test_greedy_action_rejects_nan():
  with pytest.raises(ValueError, match="finite"):
    q_learning.greedy_action(np.full(9, np.nan), np.random.default_rng(0))


# Eq. 6 -----------------------------------------------------------------------


def test_boltzmann_probabilities_hand_example():
  temperature = 0.5
  q_row = np.zeros(9)
  q_row[4] = temperature * math.log(2.0)  # weight 2, the others weight 1
  p = exploration.boltzmann_probabilities(q_row, temperature)
  expected = np.full(9, 0.1)
  expected[4] = 0.2
  np.testing.assert_allclose(p, expected, atol=1e-12)


def test_boltzmann_low_temperature_is_greedy_over_ties():
  q_row = np.array([0.0, 1.0, 1.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0])
  p = exploration.boltzmann_probabilities(q_row, 1e-6)
  expected = np.zeros(9)
  expected[[1, 2]] = 0.5
  np.testing.assert_allclose(p, expected, atol=1e-12)


def test_boltzmann_high_temperature_is_uniform():
  q_row = np.linspace(0.0, 3.0, 9)
  p = exploration.boltzmann_probabilities(q_row, 1e6)
  np.testing.assert_allclose(p, np.full(9, 1 / 9), atol=1e-5)


def test_boltzmann_is_stable_for_large_values():
  q_row = np.array([1000.0, 999.0] + [0.0] * 7)
  p = exploration.boltzmann_probabilities(q_row, 0.01)
  assert np.isfinite(p).all()
  assert p[0] == pytest.approx(1.0)
  p = exploration.boltzmann_probabilities(np.full(9, 1e300), 1.0)
  np.testing.assert_allclose(p, np.full(9, 1 / 9))


@pytest.mark.parametrize("temperature", [0.0, -1.0, float("nan"),
                                         float("inf")])
def test_boltzmann_rejects_bad_temperature(temperature):
  with pytest.raises(ValueError, match="temperature"):
    exploration.boltzmann_probabilities(np.zeros(9), temperature)


def test_boltzmann_action_samples_eq6_frequencies():
  q_row = np.zeros(9)
  q_row[4] = math.log(2.0)  # P(4) = 0.2 at T = 1
  rng = np.random.default_rng(0)
  picks = np.array([exploration.boltzmann_action(q_row, 1.0, rng)
                    for _ in range(10_000)])
  assert np.mean(picks == 4) == pytest.approx(0.2, abs=0.015)
  assert np.mean(picks == 0) == pytest.approx(0.1, abs=0.015)


def test_reflexive_boltzmann_prefers_low_values():
  q_row = np.zeros(9)
  q_row[3] = -1.0
  rng = np.random.default_rng(1)
  picks = {exploration.reflexive_boltzmann_action(q_row, 0.01, rng)
           for _ in range(100)}
  assert picks == {3}


# Temperature schedules -------------------------------------------------------


def test_exponential_schedule_values():
  schedule = exploration.TemperatureSchedule(1.0, 0.01, 100)
  assert schedule.value(0) == pytest.approx(1.0)
  assert schedule.value(50) == pytest.approx(0.1)
  assert schedule.value(100) == pytest.approx(0.01)
  assert schedule.value(10_000) == pytest.approx(0.01)


def test_linear_schedule_values():
  schedule = exploration.TemperatureSchedule(1.0, 0.5, 10, kind="linear")
  assert schedule.value(5) == pytest.approx(0.75)
  assert schedule.value(20) == pytest.approx(0.5)


@pytest.mark.parametrize("args", [(0.0, 0.1, 10), (1.0, -0.1, 10),
                                  (1.0, 0.1, 0), (1.0, 0.1, 10, "cosine")])
def test_schedule_rejects_bad_parameters(args):
  with pytest.raises(ValueError, match="TemperatureSchedule|schedule kind"):
    exploration.TemperatureSchedule(*args)


def test_schedule_rejects_negative_step():
  with pytest.raises(ValueError, match="negative"):
    exploration.goal_directed_schedule().value(-1)


# ActionHold ------------------------------------------------------------------


def test_action_hold_holds_until_the_state_changes():
  hold = holding.ActionHold(max_hold_steps=30)
  assert hold.needs_decision(5)
  hold.start(5, 2)
  assert not hold.needs_decision(5)  # started, not yet acted: keep it
  hold.tick(0.0)
  assert not hold.needs_decision(5)
  assert hold.action == 2
  hold.tick(1.0)
  assert hold.needs_decision(6)
  held = hold.finish()
  assert held == holding.HeldAction(state=5, action=2, rewards=(0.0, 1.0))
  assert held.steps == 2
  assert not hold.active and hold.needs_decision(6)


def test_action_hold_respects_the_cap():
  hold = holding.ActionHold(max_hold_steps=3)
  hold.start(7, 0)
  hold.tick(0.0)
  hold.tick(0.0)
  assert not hold.needs_decision(7)
  hold.tick(0.0)
  assert hold.needs_decision(7)
  assert hold.finish().steps == 3


def test_action_hold_default_cap_is_one_second():
  hold = holding.ActionHold()
  assert hold.max_hold_steps == 30
  assert hold.max_hold_steps * paper.CONTROL_TIMESTEP == pytest.approx(1.0)


def test_action_hold_misuse_is_reported():
  hold = holding.ActionHold()
  with pytest.raises(RuntimeError, match="start"):
    hold.tick(0.0)
  hold.start(1, 1)
  with pytest.raises(RuntimeError, match="before any tick"):
    hold.finish()
  with pytest.raises(RuntimeError, match="finish"):
    hold.start(2, 2)
  with pytest.raises(ValueError, match="max_hold_steps"):
    holding.ActionHold(0)


def test_held_transition_feeds_the_update():
  hold = holding.ActionHold()
  hold.start(0, 1)
  for reward in (0.0, 0.0, 3.0):
    hold.tick(reward)
  held = hold.finish()
  q = _table()
  _update(q, held.state, held.action, held.rewards, 2, True, alpha=1.0, gamma=0.8,
          backup="max", discounting="smdp")
  assert q[0, 1] == pytest.approx(0.64 * 3.0)  # gamma^2 * 3


def test_grouped_updates_with_and_without_repeated_entries_follow_one_rule():
  """Small batches without repeats take a shortcut; it must give the grouped
  rule's numbers exactly: c updates towards the targets' mean."""
  rng = np.random.default_rng(3)
  for size in (1, 5, 40, 300):
    for repeats in (False, True):
      values = rng.normal(size=500)
      index = (rng.choice(500, size, replace=False) if not repeats
               else rng.integers(0, 20, size))
      target = rng.normal(size=size)
      expected = values.copy()
      entries, inverse, counts = np.unique(index, return_inverse=True, return_counts=True)
      mean = np.bincount(inverse, weights=target, minlength=entries.size) / counts
      keep = (1.0 - 0.05) ** counts
      expected[entries] = keep * expected[entries] + (1.0 - keep) * mean
      q_learning.grouped_update(values, index, target, 0.05)
      np.testing.assert_array_equal(values, expected)
