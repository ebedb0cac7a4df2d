"""W-learning and GM-Sarsa: their updates and rules on small hand-made tables."""

import numpy as np
import pytest

from mjsoccer.learners import coordination
from mjsoccer.learners import exploration
from mjsoccer.learners import holding
from mjsoccer.learners import modular
from mjsoccer.perception import states

GAMMA_G, GAMMA_R = 0.8, 0.1
G, R = states.N_STATES_G, states.N_STATES_R


def _modules(discounting_g="smdp"):
  return modular.paper_modules(gamma_g=GAMMA_G, discounting_g=discounting_g, gamma_r=GAMMA_R,
                               discounting_r="decision")


def _held(envs, g, r, action, collisions, steps):
  """Finished holds as the runner gives them under COLLISION_COUNT rewards."""
  n = len(envs)
  return holding.HeldBatch(env=np.array(envs), state=np.array(g) * R + np.array(r),
                           action=np.array(action), hold_return=-np.array(collisions, float),
                           steps=np.array(steps), bootstrap=np.zeros(n))


def _fixed(value):
  return exploration.TemperatureSchedule(value, value, 1)


def test_each_module_reads_its_own_return_and_discount_from_a_hold():
  q_g, q_r = _modules()
  goal, collisions, steps = np.array([1.0, 0.0]), np.array([2.0, 3.0]), np.array([4, 5])
  np.testing.assert_allclose(q_g.hold_return(goal, collisions, steps), [3 * 0.8**3, 0.0])
  np.testing.assert_allclose(q_g.bootstrap(steps), [0.8**4, 0.8**5])
  np.testing.assert_allclose(q_r.hold_return(goal, collisions, steps), [-2.0, -3.0])
  np.testing.assert_allclose(q_r.bootstrap(steps), [0.1, 0.1])
  decision_g, _ = _modules("decision")
  np.testing.assert_allclose(decision_g.hold_return(goal, collisions, steps), [3.0, 0.0])


def test_a_collision_module_with_smdp_discounting_is_refused():
  with pytest.raises(ValueError, match="decision"):
    modular.Module("r", 0.0, -1.0, 0.1, "smdp", "min")


def test_a_hold_whose_return_is_not_a_collision_count_is_refused():
  q_g, q_r = np.zeros((G, 9)), np.zeros((R, 9))
  learner = modular.WLearner(q_g, q_r, _modules(), modular.WLearningConfig(), num_envs=1)
  held = _held([0], [0], [0], [0], collisions=[0], steps=[3])
  held = holding.HeldBatch(held.env, held.state, held.action, np.array([3.0]), held.steps,
                           held.bootstrap)  # A goal reward: the runner's weights were wrong.
  with pytest.raises(ValueError, match="COLLISION_COUNT"):
    learner.update(held, np.array([0]), np.array([True]))


def test_w_learning_moves_only_the_losers_w_towards_what_it_lost():
  q_g, q_r = np.zeros((G, 9)), np.zeros((R, 9))
  q_g[5] = [0, 0, 2.0, 0, 0, 0, 0, 0, 0]  # Q^g's best action in s^g = 5 is 2, worth 2.
  q_r[3] = [-0.2] * 9
  q_r[3, 4] = 0.0  # Q^r's best action in s^r = 3 is 4, worth 0.
  q_r[7] = [-0.5] * 9  # min_a Q^r(s^r = 7, a) = -0.5.
  learner = modular.WLearner(q_g, q_r, _modules(), modular.WLearningConfig(alpha=1.0),
                             num_envs=2)
  learner.winner[:] = 0  # Q^g chose both holds (action 2).
  learner.update(_held([0], [5], [3], [2], collisions=[1], steps=[6]), np.array([5 * R + 7]),
                 np.array([False]))
  # Q^r lost: Q^r(3, a*) - (-1 + 0.1 * min Q^r(7, .)) = 0 - (-1.05).
  assert learner.w[1][3] == pytest.approx(1.05)
  assert not learner.w[0].any()  # The winner's W is not updated.
  learner.winner[:] = 1  # Now Q^r chose; a goal ended the hold: no bootstrap.
  learner.update(_held([1], [5], [3], [4], collisions=[0], steps=[2]), np.array([5 * R + 7]),
                 np.array([True]))
  assert learner.w[0][5] == pytest.approx(2.0 - 3 * 0.8)  # Q^g(5, a*) - 3 gamma^(k-1).
  assert learner.w[1][3] == pytest.approx(1.05)


def test_w_learning_lets_the_module_with_the_greatest_w_choose():
  q_g, q_r = np.zeros((G, 9)), np.zeros((R, 9))
  q_g[:, 1] = 1.0  # Q^g wants action 1 everywhere, Q^r action 7.
  q_r[:, 7] = 0.5
  w_g, w_r = np.full(G, 0.3), np.full(R, 0.1)
  w_r[2] = 0.9
  policy = coordination.WLearningPolicy(q_g, q_r, w_g, w_r[:, None])  # As saved: (11, 1).
  rng = np.random.default_rng(0)
  assert policy.act(0, 2, None, rng) == 7 and policy.chooser(0, 2) == "r"
  assert policy.act(0, 1, None, rng) == 1 and policy.chooser(0, 1) == "g"
  w_r[4] = 0.3  # A tie: Q^g chooses.
  assert coordination.WLearningPolicy(q_g, q_r, w_g, w_r).chooser(0, 4) == "g"
  # Learning explores which module wins through eq. 6 over (W^g, W^r).
  learner = modular.WLearner(q_g, q_r, _modules(),
                             modular.WLearningConfig(temperature=_fixed(1e-3)), num_envs=1,
                             w_g=w_g, w_r=w_r)
  assert learner.choose(np.array([0 * R + 2]), rng, envs=np.array([0]))[0] == 7
  assert learner.winner[0] == 1


def test_gm_sarsa_learns_each_module_on_the_arbiters_next_action():
  q_g, q_r = np.zeros((G, 9)), np.zeros((R, 9))
  q_g[9] = np.arange(9) / 10.0  # In the next state s^g = 9 the sum prefers action 8 ...
  q_r[6] = 0.0
  q_r[6, 8] = -0.6  # ... unless Q^r's -0.6 there outweighs it: the arbiter takes 7.
  learner = modular.GMSarsaLearner(q_g, q_r, _modules(),
                                   modular.GMSarsaConfig(alpha=1.0, temperature=_fixed(1e-4)),
                                   num_envs=1)
  learner.update(_held([0], [4], [2], [3], collisions=[2], steps=[5]), np.array([9 * R + 6]),
                 np.array([False]))
  assert learner.q[0][4, 3] == 0.0 and learner.pending[0]  # Waits for the next action.
  action = learner.choose(np.array([9 * R + 6]), np.random.default_rng(0), envs=np.array([0]))
  assert action[0] == 7 and not learner.pending[0]
  assert learner.q[0][4, 3] == pytest.approx(0.8**5 * 0.7)  # 0 + gamma_g^k Q^g(9, 7).
  assert learner.q[1][2, 3] == pytest.approx(-2 + 0.1 * 0.0)  # -2 + gamma_r Q^r(6, 7).


def test_gm_sarsa_updates_a_goal_at_once_and_a_truncation_by_its_expectation():
  q_g, q_r = np.zeros((G, 9)), np.zeros((R, 9))
  q_g[9, 0] = 1.0
  learner = modular.GMSarsaLearner(q_g, q_r, _modules(),
                                   modular.GMSarsaConfig(alpha=1.0, temperature=_fixed(1e-4)),
                                   num_envs=2)
  learner.update(_held([0, 1], [4, 4], [2, 2], [3, 5], collisions=[0, 1], steps=[2, 1]),
                 np.array([9 * R + 6, 9 * R + 6]), np.array([True, False]))
  assert learner.q[0][4, 3] == pytest.approx(3 * 0.8)  # The goal, on the hold's 2nd step.
  assert learner.pending.tolist() == [False, True]
  learner.end_trials(np.array([0, 1]))  # The second hold was cut by the time limit.
  assert not learner.pending.any()
  assert learner.q[0][4, 5] == pytest.approx(0.8 * 1.0)  # Eq. 6 at T ~ 0 takes action 0.
  assert learner.q[1][2, 5] == pytest.approx(-1.0)


def test_gm_sarsa_acts_greedily_on_its_relearned_sum():
  spec = coordination.get_coordination("gm_sarsa")
  q_g, q_r = np.zeros((G, 9)), np.zeros((R, 9))
  q_g[0, 2], q_r[0, 2], q_r[0, 6] = 1.0, -2.0, 0.5
  policy = spec.policy_from_tables({"gm_sarsa_qg": q_g, "gm_sarsa_qr": q_r})
  assert policy.act(0, 0, None, np.random.default_rng(0)) == 6
  assert spec.tables == ("gm_sarsa_qg", "gm_sarsa_qr")
  assert spec.cost_tables == ("qg", "qr", "gm_sarsa")
  assert coordination.get_coordination("w_learning").tables == (
      "qg", "qr", "w_learning_wg", "w_learning_wr")
  with pytest.raises(ValueError, match="not given"):
    spec.policy_from_tables({"gm_sarsa_qg": q_g})


def test_learners_checkpoint_and_restore_everything_they_need():
  q_g, q_r = np.random.default_rng(1).random((G, 9)), -np.random.default_rng(2).random((R, 9))
  learner = modular.GMSarsaLearner(q_g, q_r, _modules(), modular.GMSarsaConfig(), num_envs=3)
  learner.update(_held([1], [4], [2], [3], collisions=[1], steps=[3]), np.array([7]),
                 np.array([False]))
  copy = modular.GMSarsaLearner(np.zeros((G, 9)), np.zeros((R, 9)), _modules(),
                                modular.GMSarsaConfig(), num_envs=3)
  copy.restore(learner.arrays())
  for a, b in zip(learner.arrays().values(), copy.arrays().values()):
    np.testing.assert_array_equal(a, b)
