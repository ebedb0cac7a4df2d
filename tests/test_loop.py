"""The one trial loop and its vectorised pieces: holds, batch updates, exploration."""

import numpy as np
import pytest
from chain_env import FORWARD
from chain_env import ChainEnv

from mjsoccer.learners import exploration
from mjsoccer.learners import holding
from mjsoccer.learners import q_learning
from mjsoccer.rollout import loop
from mjsoccer.tasks.vector import TrialStart
from mjsoccer.tasks.vector import VectorStep
from mjsoccer.training import agents


def _learner(gamma=0.8, discounting="decision", temperature=1.0, n_states=8):
  return agents.TabularLearner(np.zeros((n_states, q_learning.N_ACTIONS)), alpha=0.5, gamma=gamma,
                               backup=agents.BACKUP_MAX, discounting=discounting,
                               temperature=lambda steps: temperature)


# Held actions -------------------------------------------------------------------


@pytest.mark.parametrize("discounting", ["decision", "smdp"])
def test_held_actions_give_the_scalar_hold_return_and_bootstrap(discounting):
  holds = holding.HeldActions(2, max_hold_steps=3, gamma=0.5, discounting=discounting)
  states = np.array([4, 7])
  assert holds.needs_decision(states).all()
  holds.start(np.array([True, True]), states, np.array([1, 2]))
  rewards = [np.array([1.0, 0.0]), np.array([0.0, 0.0]), np.array([2.0, 3.0])]
  for reward in rewards:
    assert not holds.needs_decision(states).any()
    holds.tick(reward)
  assert holds.needs_decision(states).all()  # The cap of 3 steps.
  held = holds.finish(np.array([True, True]))
  for i in range(2):
    sequence = [float(r[i]) for r in rewards]
    assert held.hold_return[i] == pytest.approx(holding.hold_return(sequence, 0.5, discounting))
    assert held.bootstrap[i] == pytest.approx(holding.bootstrap_factor(0.5, 3, discounting))
  np.testing.assert_array_equal(held.steps, [3, 3])
  np.testing.assert_array_equal(held.action, [1, 2])


def test_held_actions_end_when_the_state_changes():
  holds = holding.HeldActions(2, max_hold_steps=30)
  holds.start(np.array([True, True]), np.array([0, 0]), np.array([3, 3]))
  holds.tick(np.zeros(2))
  np.testing.assert_array_equal(holds.needs_decision(np.array([0, 1])), [False, True])


def test_held_actions_misuse_is_reported():
  holds = holding.HeldActions(1)
  holds.start(np.array([True]), np.array([0]), np.array([0]))
  with pytest.raises(RuntimeError, match="finish"):
    holds.start(np.array([True]), np.array([0]), np.array([0]))
  with pytest.raises(RuntimeError, match="at least one control step"):
    holds.finish(np.array([True]))
  with pytest.raises(ValueError, match="max_hold_steps"):
    holding.HeldActions(1, max_hold_steps=0)


# Batch updates -------------------------------------------------------------------


def test_batch_update_equals_eq4_for_distinct_pairs():
  rng = np.random.default_rng(0)
  q = rng.normal(size=(6, 9))
  expected = q.copy()
  s, a, s_next = np.array([0, 1, 2]), np.array([3, 4, 5]), np.array([3, 4, 5])
  terminal = np.array([False, True, False])
  for i in range(3):  # Eq. 4 by hand: a 2-step smdp hold of rewards (1, 0.5), gamma 0.8.
    target = 1.0 + 0.8 * 0.5 + (0.0 if terminal[i] else 0.8**2 * expected[s_next[i]].max())
    expected[s[i], a[i]] = 0.7 * expected[s[i], a[i]] + 0.3 * target
  q_learning.batch_update(q, s, a, np.full(3, 1.0 + 0.8 * 0.5), np.full(3, 0.64), s_next,
                          terminal, alpha=0.3, backup="max")
  np.testing.assert_allclose(q, expected, atol=1e-12)


def test_batch_update_of_one_pair_twice_is_two_updates_to_the_same_target():
  q = np.zeros((2, 9))
  q_learning.batch_update(q, np.array([0, 0]), np.array([1, 1]), np.array([3.0, 3.0]),
                          np.full(2, 0.8), np.array([1, 1]), np.array([True, True]),
                          alpha=0.5, backup="max")
  assert q[0, 1] == pytest.approx(3.0 * (1 - 0.5**2))  # 0 -> 1.5 -> 2.25
  assert np.count_nonzero(q) == 1


def test_batch_update_min_backup_is_eq7():
  q = np.zeros((2, 9))
  q[1] = [-1.0, -0.5] + [0.0] * 7
  q_learning.batch_update(q, np.array([0]), np.array([4]), np.array([0.0]), np.array([0.1]),
                          np.array([1]), np.array([False]), alpha=0.5, backup="min")
  assert q[0, 4] == pytest.approx(-0.05)  # 0.5 * (0 + 0.1 * -1)


# Exploration ----------------------------------------------------------------------


def test_boltzmann_actions_sample_eq6_per_row_temperature():
  rng = np.random.default_rng(1)
  rows = np.tile(np.array([0.0, 1.0, 2.0] + [0.0] * 6), (40_000, 1))
  temperatures = np.repeat([0.5, 5.0], 20_000)
  actions = exploration.boltzmann_actions(rows, temperatures, rng)
  for half, temperature in ((slice(0, 20_000), 0.5), (slice(20_000, None), 5.0)):
    frequencies = np.bincount(actions[half], minlength=9) / 20_000
    expected = exploration.boltzmann_probabilities(rows[0], temperature)
    np.testing.assert_allclose(frequencies, expected, atol=0.012)


def test_greedy_actions_break_ties_uniformly():
  rng = np.random.default_rng(2)
  rows = np.tile(np.array([1.0, 0.0, 1.0] + [0.0] * 6), (9000, 1))
  counts = np.bincount(exploration.greedy_actions(rows, rng), minlength=9)
  assert counts[1] == 0 and counts[3:].sum() == 0
  assert abs(counts[0] - counts[2]) < 400


# The trial runner ------------------------------------------------------------------


def _run_chain(env, *, decide, learner=None, trials=None, time_limit=10, budget=None):
  outcomes = []
  starts = {"left": trials}

  def next_trial(index):
    if starts["left"] is None:
      return TrialStart()
    if starts["left"] == 0:
      return None
    starts["left"] -= 1
    return TrialStart()

  runner = loop.TrialRunner(env, key="g", decide=decide, next_trial=next_trial,
                            on_trial_end=lambda i, o: outcomes.append((i, o)),
                            max_hold_steps=30, time_limit_steps=time_limit, learner=learner,
                            rewards=loop.REWARDS["shoot"])
  runner.run(budget=budget)
  return runner, outcomes


def test_runner_accounts_goals_time_limits_and_decisions():
  env = ChainEnv(2, length=3)
  # Env 0 always goes forward: a goal after 3 steps and 3 decisions (the
  # state changes every step). Env 1 never moves: the time limit, 1 decision
  # per 30-step cap.
  decide = lambda states, decision, ids: np.where(ids == 0, FORWARD, 0)
  runner, outcomes = _run_chain(env, decide=decide, trials=4, time_limit=10)
  by_env = {0: [], 1: []}
  for index, outcome in outcomes:
    by_env[index].append(outcome)
  assert len(outcomes) == 4
  assert all(o.success and o.steps == 3 and o.decisions == 3 for o in by_env[0])
  assert all(not o.success and o.steps == 10 and o.decisions == 1 for o in by_env[1])
  assert runner.total_steps == sum(o.steps for _, o in outcomes)


def test_runner_budget_truncates_and_starts_no_more_trials():
  env = ChainEnv(3, length=100)
  runner, outcomes = _run_chain(env, decide=lambda s, d, ids: np.full(ids.size, FORWARD),
                                budget=30, time_limit=1000)
  assert runner.total_steps == 30 and len(outcomes) == 3
  assert not any(o.success for _, o in outcomes)


def test_runner_learns_the_chain_and_goals_do_not_bootstrap():
  env = ChainEnv(8, length=3)
  learner = _learner(gamma=0.8, temperature=1.0)
  rng = np.random.default_rng(3)
  _run_chain(env, decide=lambda s, decision, ids: learner.choose(decision[ids], rng),
             learner=learner, budget=20_000, time_limit=50)
  # Q*(cell, forward) = 3 * 0.8^(2 - cell) with decision discounting.
  np.testing.assert_allclose(learner.q[[0, 1, 2], FORWARD], [3 * 0.64, 3 * 0.8, 3.0], atol=0.05)
  assert learner.q[3].max() == 0.0  # The goal cell is terminal: never updated.


def test_runner_continues_identically_after_a_restore():
  def make():
    env = ChainEnv(4, length=5)
    learner = _learner(temperature=2.0)
    rng = np.random.default_rng(4)
    runner = loop.TrialRunner(env, key="g", decide=lambda s, d, ids: learner.choose(d[ids], rng),
                              next_trial=lambda i: TrialStart(), on_trial_end=lambda i, o: None,
                              max_hold_steps=3, time_limit_steps=20, learner=learner)
    return env, learner, rng, runner

  env, learner, rng, runner = make()
  runner.run(until_steps=101)
  saved = (runner.arrays(), env.get_state(), learner.q.copy(), rng.bit_generator.state)
  runner.run(budget=400)
  expected = learner.q.copy()

  env, learner, rng, runner = make()
  runner.restore(saved[0])
  env.set_state(*saved[1])
  learner.q[:] = saved[2]
  rng.bit_generator.state = saved[3]
  runner.run(budget=400)
  np.testing.assert_array_equal(learner.q, expected)


def test_runner_rejects_an_unknown_decision_key():
  with pytest.raises(ValueError, match="unknown decision key 'x'"):
    loop.TrialRunner(ChainEnv(1), key="x", decide=None, next_trial=None, on_trial_end=None,
                     max_hold_steps=1, time_limit_steps=1)


# Dyna-Q -------------------------------------------------------------------------


def _one_forward_episode(learner, length=5):
  env = ChainEnv(1, length=length)
  _run_chain(env, decide=lambda s, d, ids: np.full(ids.size, FORWARD), learner=learner,
             trials=1, time_limit=50)


def test_dyna_planning_carries_a_goal_back_to_the_start_in_one_episode():
  from mjsoccer.learners import dyna
  plain = _learner(gamma=0.8, temperature=1.0)
  _one_forward_episode(plain)
  # One-step Q-learning moves the reward back one decision per visit.
  assert plain.q[4, FORWARD] > 0 and plain.q[:4, FORWARD].max() == 0
  planned = _learner(gamma=0.8, temperature=1.0)
  planned.model = dyna.TransitionModel(8, q_learning.N_ACTIONS)
  planned.planning_interval, planned.planning_sweeps, planned.planning_min_count = 1, 10, 1
  _one_forward_episode(planned)
  # Q*(cell, forward) = 3 * 0.8^(4 - cell) along the whole corridor.
  np.testing.assert_allclose(planned.q[:5, FORWARD], 3 * 0.8 ** np.arange(4, -1, -1), atol=1e-9)


def test_dyna_sweep_is_the_expected_backup_over_counted_outcomes():
  from mjsoccer.learners import dyna
  model = dyna.TransitionModel(3, 2)
  # (0, 0) reaches the goal (terminal, R=3) twice and state 1 (R=0, B=0.5) twice.
  model.add([0, 0, 0, 0], [0, 0, 0, 0], [2, 2, 1, 1], [3.0, 3.0, 0.0, 0.0],
            [0.5] * 4, [True, True, False, False])
  model.add([1], [1], [2], [1.0], [0.5], [True])  # Seen once: untrusted at min_count 2.
  q = np.zeros((3, 2))
  q[1] = [0.0, 2.0]
  model.sweep(q, backup="max", sweeps=1, min_count=2)
  assert q[0, 0] == pytest.approx(0.5 * 3.0 + 0.5 * (0.0 + 0.5 * 2.0))
  assert q[1, 1] == 2.0  # Not trusted: left as it was.
  restored = dyna.TransitionModel(3, 2)
  restored.restore(model.arrays())
  np.testing.assert_array_equal(restored.pair_counts(), model.pair_counts())


class ContactEnv(ChainEnv):
  """The chain, with robot-enemy contact at the trial's steps where ``contact(step)``."""

  def __init__(self, contact, **kwargs):
    super().__init__(1, **kwargs)
    self.contact = contact

  def start_trials(self, ids, starts):
    super().start_trials(ids, starts)
    self.clock = np.zeros(self.num_envs, np.int64)

  def step(self, actions, running):
    result = super().step(actions, running)
    self.clock += 1
    return VectorStep(result.states, result.goal, self.contact(self.clock))


def _contact_runner(env, outcomes, time_limit_steps):
  return loop.TrialRunner(env, key="g", decide=lambda s, d, ids: np.zeros(1),
                          next_trial=lambda i: TrialStart() if not outcomes else None,
                          on_trial_end=lambda i, o: outcomes.append(o), max_hold_steps=30,
                          time_limit_steps=time_limit_steps)


def test_runner_counts_contact_steps_and_contact_onsets():
  outcomes = []
  # Contact at steps 2, 3, 4, 7 and 10 of the trial: 5 contact steps, 3 onsets.
  env = ContactEnv(lambda step: np.isin(step, [2, 3, 4, 7, 10]), length=100)
  _contact_runner(env, outcomes, time_limit_steps=10).run()
  assert (outcomes[0].collisions, outcomes[0].collision_onsets) == (5, 3)
  # The last contact is still going on when the time limit ends the trial.
  assert outcomes[0].contact_lengths == (3, 1, 1)


def test_contact_lengths_survive_a_checkpoint_mid_contact():
  def pinned(step):  # Contact from step 3 to step 8.
    return (step >= 3) & (step <= 8)
  first, second = [], []
  runner = _contact_runner(ContactEnv(pinned, length=100), first, time_limit_steps=12)
  runner._start_waiting()
  for _ in range(5):
    runner.step()
  resumed = _contact_runner(ContactEnv(pinned, length=100), second, time_limit_steps=12)
  resumed.restore(runner.arrays())
  resumed.env.clock = runner.env.clock.copy()
  resumed.env.cell = runner.env.cell.copy()
  resumed.run()
  assert second[0].contact_lengths == (6,)


def test_step_batches_report_the_state_before_the_step():
  seen = []
  outcomes = []
  runner = loop.TrialRunner(ChainEnv(1, length=3), key="g",
                            decide=lambda s, d, ids: np.full(ids.size, FORWARD),
                            next_trial=lambda i: TrialStart() if not outcomes else None,
                            on_trial_end=lambda i, o: outcomes.append(o), max_hold_steps=30,
                            time_limit_steps=10,
                            on_step=lambda batch: seen.append(int(batch.decision_state[0])))
  runner.run()
  assert seen == [0, 1, 2]  # Cells 0, 1, 2 stepped from; the third step reaches the goal.


def test_the_trials_the_budget_cuts_are_marked_as_cut_when_they_end():
  env = ChainEnv(2, length=50)  # Never reached: every trial runs into the budget.
  marks = []
  runner = loop.TrialRunner(
      env, key="g", decide=lambda states, decision, ids: np.full(len(ids), FORWARD),
      next_trial=lambda index: TrialStart(),
      on_trial_end=lambda index, outcome: marks.append((outcome.cut_by_budget, outcome.steps)),
      max_hold_steps=30, time_limit_steps=30, rewards=loop.REWARDS["shoot"])
  runner.run(budget=80)  # Each env's first trial hits its time limit, its second the budget.
  assert sorted(marks) == [(False, 30), (False, 30), (True, 10), (True, 10)]


class _HoldRecorder:
  """A learner that keeps the holds it is given."""

  def __init__(self, gamma, discounting):
    self.gamma, self.discounting, self.steps = gamma, discounting, 0
    self.returns = []

  def update(self, held, next_states, terminal):
    self.returns += held.hold_return.tolist()


@pytest.mark.parametrize("cost, discounting, expected", [
    # Two 5-step holds (the cap; the chain's state never changes without FORWARD),
    # contact at steps 2, 3, 4 (the first hold's 2nd-4th) and 7, 10 (the second's 2nd, 5th).
    ("step", "decision", [-3.0, -2.0]),
    ("onset", "decision", [-1.0, -2.0]),
    ("hold", "decision", [-1.0, -1.0]),
    ("step", "smdp", [-(0.5 + 0.25 + 0.125), -(0.5 + 0.0625)]),
    ("onset", "smdp", [-0.5, -(0.5 + 0.0625)]),
    ("hold", "smdp", [-0.5, -0.5]),
])
def test_each_collision_cost_on_hand_made_holds(cost, discounting, expected):
  learner = _HoldRecorder(0.5, discounting)
  outcomes = []
  env = ContactEnv(lambda step: np.isin(step, [2, 3, 4, 7, 10]), length=100)
  loop.TrialRunner(env, key="g", decide=lambda s, d, ids: np.zeros(ids.size, np.int64),
                   next_trial=lambda i: TrialStart() if not outcomes else None,
                   on_trial_end=lambda i, o: outcomes.append(o), max_hold_steps=5,
                   time_limit_steps=10, learner=learner, rewards=(3.0, -1.0),
                   collision_cost=cost).run()
  assert learner.returns == pytest.approx(expected)
  assert (outcomes[0].collisions, outcomes[0].collision_onsets) == (5, 3)  # Counted as before.


def test_an_unknown_collision_cost_is_refused():
  with pytest.raises(ValueError, match="collision cost.*step, onset, hold"):
    loop.TrialRunner(ChainEnv(1), key="g", decide=None, next_trial=None, on_trial_end=None,
                     max_hold_steps=5, time_limit_steps=10, collision_cost="contact")
