"""Tests of the coordination methods (eqs. 10-12) and their registry."""

import numpy as np
import pytest

from mjsoccer.learners import coordination
from mjsoccer.learners import q_learning
from mjsoccer.perception import states

N_G, N_R, N_C = 319, 11, 3770


def _tables():
  return np.zeros((N_G, 9)), np.zeros((N_R, 9))


def test_registry_lists_the_methods():
  assert list(coordination.COORDINATIONS) == [
      "only_qg", "sum", "switch", "learn", "scratch", "top_q", "min_worst", "soft_sum",
      "w_learning", "gm_sarsa"]
  assert coordination.PAPER_METHODS == ("only_qg", "sum", "switch", "learn", "scratch")
  for name, spec in coordination.COORDINATIONS.items():
    assert spec.name == name and spec.description
    assert spec.learns == (name in ("learn", "scratch", "w_learning", "gm_sarsa"))
    assert spec.state_space == ("c" if name in ("learn", "scratch") else "g")
    assert (spec.build is None) == spec.learns
    assert (spec.initial_table is None) != (name in ("learn", "scratch"))
    assert spec.learns == bool(spec.learned)


@pytest.mark.parametrize("name, decision_key, tables, record_space", [
    ("only_qg", "g", ("qg",), "g"),
    ("sum", "gr", ("qg", "qr"), "c"),
    ("switch", "gr", ("qg", "qr"), "c"),
    ("top_q", "gr", ("qg", "qr"), "c"),
    ("min_worst", "gr", ("qg", "qr"), "c"),
    ("soft_sum", "gr", ("qg", "qr"), "c"),
    ("learn", "c", ("learn",), "c"),
    ("scratch", "c", ("scratch",), "c"),
    ("w_learning", "gr", ("qg", "qr", "w_learning_wg", "w_learning_wr"), "c"),
    ("gm_sarsa", "gr", ("gm_sarsa_qg", "gm_sarsa_qr"), "c"),
])
def test_each_method_says_what_it_reads_and_holds_for(name, decision_key, tables,
                                                      record_space):
  spec = coordination.get_coordination(name)
  assert (spec.decision_key, spec.tables, spec.record_space) == (
      decision_key, tables, record_space)


def test_a_spec_whose_decision_state_it_cannot_read_is_refused():
  with pytest.raises(ValueError, match="decision_key must be one of"):
    coordination.CoordinationSpec("x", "x", learns=False, state_space="g",
                                  decision_key="c")


def test_unknown_method_error_names_the_choices():
  with pytest.raises(ValueError) as error:
    coordination.get_coordination("x")
  assert str(error.value) == (
      "unknown coordination method 'x'; choose one of: only_qg, sum, switch, "
      "learn, scratch, top_q, min_worst, soft_sum, w_learning, gm_sarsa")


def test_top_q_lets_the_module_with_the_greatest_best_value_choose():
  q_g, q_r = _tables()
  g, r = 7, 2
  q_g[g, :] = 0.1
  q_g[g, 4] = 0.6  # Q^g's best: 0.6 at action 4
  q_r[r, :] = -1.0
  q_r[r, 8] = 0.0  # Q^r's best: 0.0 at action 8
  policy = coordination.get_coordination("top_q").build(q_g, q_r, None)
  rng = np.random.default_rng(0)
  assert policy.chooser(g, r) == "g" and policy.act(g, r, None, rng) == 4
  q_g[g, :] = -2.0  # now Q^g's best (-2) is below Q^r's (0)
  policy = coordination.TopQPolicy(q_g, q_r)
  assert policy.chooser(g, r) == "r" and policy.act(g, r, None, rng) == 8
  np.testing.assert_array_equal(policy.action_values(g, r, None), q_r[r])


def test_top_q_breaks_a_tie_of_best_values_for_q_g():
  q_g, q_r = _tables()
  q_g[3, 1] = 0.5
  q_r[5, 6] = 0.5
  assert coordination.TopQPolicy(q_g, q_r).chooser(3, 5) == "g"


def test_min_worst_minimises_the_largest_loss_of_any_module():
  q_g, q_r = _tables()
  g, r = 9, 1
  # Q^g: best 1.0 at a0; Q^r: best 0.0 at a2. Losses (g, r) per action:
  # a0 (0, 1.0) -> 1.0; a1 (0.3, 0.2) -> 0.3; a2 (0.9, 0) -> 0.9;
  # a3..a8 (1.0, 0.5) -> 1.0. The least worst loss is a1's, an action
  # neither module prefers.
  q_g[g, :3] = [1.0, 0.7, 0.1]
  q_r[r, :] = -0.5
  q_r[r, :3] = [-1.0, -0.2, 0.0]
  policy = coordination.get_coordination("min_worst").build(q_g, q_r, None)
  np.testing.assert_allclose(policy.action_values(g, r, None)[:4],
                             [-1.0, -0.3, -0.9, -1.0])
  assert policy.act(g, r, None, np.random.default_rng(0)) == 1
  # A module that is indifferent (all equal) never limits the choice:
  q_r[r, :] = -0.3
  policy = coordination.MinWorstPolicy(q_g, q_r)
  assert policy.act(g, r, None, np.random.default_rng(0)) == 0


def test_min_worst_differs_from_the_sum_where_one_module_would_lose_much():
  q_g, q_r = _tables()
  g, r = 0, 0
  # a0: Q^g 1.0, Q^r -0.6 (sum 0.4, worst loss 0.6);
  # a1: Q^g 0.5, Q^r -0.2 (sum 0.3, worst loss 0.5); a2..a8: Q^g 0, Q^r 0
  # (sum 0, worst loss 1.0).
  q_g[g, :2] = [1.0, 0.5]
  q_r[r, :2] = [-0.6, -0.2]
  rng = np.random.default_rng(0)
  assert coordination.SumPolicy(q_g, q_r).act(g, r, None, rng) == 0
  assert coordination.MinWorstPolicy(q_g, q_r).act(g, r, None, rng) == 1


def test_only_qg_ignores_the_enemy():
  q_g, q_r = _tables()
  q_g[10, 3] = 1.0
  q_r[:, 3] = -1.0  # Q^r would forbid action 3
  policy = coordination.get_coordination("only_qg").build(q_g, q_r, None)
  rng = np.random.default_rng(0)
  assert all(policy.act(10, r, None, rng) == 3 for r in range(N_R))


def test_sum_picks_the_best_summed_action_neither_behaviour_prefers():
  q_g, q_r = _tables()
  g, r = 5, 4
  q_g[g, :3] = [1.0, 0.8, 0.0]  # Q^g prefers action 0
  q_r[r, :] = -0.5
  q_r[r, :3] = [-1.0, -0.1, 0.0]  # Q^r prefers action 2
  # sums: a0 = 0.0, a1 = 0.7, a2 = 0.0, others -0.5
  rng = np.random.default_rng(0)
  assert q_learning.greedy_action(q_g[g], rng) == 0
  assert q_learning.greedy_action(q_r[r], rng) == 2
  policy = coordination.get_coordination("sum").build(q_g, q_r, None)
  np.testing.assert_allclose(policy.action_values(g, r, None)[:3],
                             [0.0, 0.7, 0.0])
  assert policy.act(g, r, None, rng) == 1


def test_summed_table_is_indexed_g_times_11_plus_r():
  rng = np.random.default_rng(1)
  q_g, q_r = rng.normal(size=(N_G, 9)), rng.normal(size=(N_R, 9))
  table = coordination.summed_table(q_g, q_r)
  assert table.shape == (3509, 9)
  np.testing.assert_array_equal(table[7 * 11 + 3], q_g[7] + q_r[3])
  np.testing.assert_array_equal(table[318 * 11 + 10], q_g[318] + q_r[10])
  policy = coordination.SumPolicy(q_g, q_r)
  np.testing.assert_array_equal(policy.action_values(200, 6, None),
                                table[200 * 11 + 6])


def _switch_tables():
  q_g, q_r = _tables()
  q_g[:, 0] = 1.0  # Q^g always says action 0
  q_r[:, 8] = 1.0  # Q^r always says action 8
  return q_g, q_r


def test_switch_uses_qr_exactly_when_only_a_large_enemy_is_seen():
  q_g, q_r = _switch_tables()
  policy = coordination.get_coordination("switch").build(q_g, q_r, None)
  rng = np.random.default_rng(0)
  both_lost = 315  # ball lost left, goal lost left
  ball_seen_goal_lost = 243  # ball left/small, goal lost left
  goal_seen_ball_lost = 261  # ball lost left, goal left/small/left
  large_center, medium_center = 5, 4  # enemy codes position * 3 + size
  assert policy.act(both_lost, large_center, None, rng) == 8
  assert policy.act(318, 2, None, rng) == 8  # both lost right, large left enemy
  assert policy.act(both_lost, medium_center, None, rng) == 0
  assert policy.act(both_lost, states.ENEMY_LOST_LEFT, None, rng) == 0
  assert policy.act(ball_seen_goal_lost, large_center, None, rng) == 0
  assert policy.act(goal_seen_ball_lost, large_center, None, rng) == 0


@pytest.mark.parametrize("rule, switched_pairs", [
    ("only_enemy_large", 4 * 3),  # 4 both-lost g states x 3 large enemies
    ("only_enemy", 4 * 9),
    ("enemy_large", 319 * 3),
    ("enemy_seen", 319 * 9),
])
def test_switch_rules_count_of_switched_states(rule, switched_pairs):
  switch_rule = coordination.get_switch_rule(rule)
  count = sum(switch_rule.uses_reflexive(g, r)
              for g in range(N_G) for r in range(N_R))
  assert count == switched_pairs


def test_switch_default_rule_is_the_papers():
  assert coordination.DEFAULT_SWITCH_RULE == "only_enemy_large"
  assert coordination.SwitchRule() == coordination.SwitchRule(
      only_enemy_seen=True, min_enemy_size=states.LARGE)


def test_switch_accepts_a_rule_object_and_rejects_unknown_names():
  q_g, q_r = _switch_tables()
  spec = coordination.get_coordination("switch")
  policy = spec.build(q_g, q_r, coordination.SwitchRule(only_enemy_seen=False))
  assert policy.act(0, 2, None, np.random.default_rng(0)) == 8
  with pytest.raises(ValueError, match="choose one of: only_enemy_large"):
    spec.build(q_g, q_r, "sometimes")


def test_eq12_initial_values_by_hand():
  q_g, q_r = _tables()
  q_g[261, 0] = 1.0  # ball lost left, goal code 0
  q_g[288, 0] = 2.0  # ball lost right, goal code 0
  q_r[5, 0] = -0.5  # enemy center/large
  q_r[2, 0] = -0.25  # enemy left/large
  q_g[318, 1] = 0.5  # both lost right
  q_r[6, 1] = -1.0  # enemy right/small
  q_c = coordination.get_coordination("learn").initial_table(q_g, q_r)
  assert q_c.shape == (N_C, 9)
  # Product state 261 * 11 + 5: Q^g + Q^r = 1 - 0.5.
  assert q_c[261 * 11 + 5, 0] == pytest.approx(0.5)
  # Occluded, goal 0, enemy left/large: 3509 + 0 * 9 + 2; stood for (261, 2).
  assert q_c[3511, 0] == pytest.approx(0.75)
  # Occluded, goal 0, enemy center/large: 3509 + 5; stood for (261, 5) and
  # (288, 5): mean(1 - 0.5, 2 - 0.5) = 1.0.
  assert q_c[3514, 0] == pytest.approx(1.0)
  # Occluded, goal lost right, enemy right/small: 3509 + 28 * 9 + 6 = 3767;
  # stood for (318, 6): 0.5 - 1.0.
  assert q_c[3767, 1] == pytest.approx(-0.5)
  assert q_c[3767, 0] == 0.0


def test_scratch_starts_from_zeros():
  rng = np.random.default_rng(2)
  q_g, q_r = rng.normal(size=(N_G, 9)), rng.normal(size=(N_R, 9))
  q_c = coordination.get_coordination("scratch").initial_table(q_g, q_r)
  np.testing.assert_array_equal(q_c, np.zeros((N_C, 9)))


def test_learn_temperatures_are_high_only_at_substates():
  config = coordination.LearnConfig(alpha=0.1)
  temperatures = config.temperatures(0)
  assert temperatures.shape == (N_C,)
  np.testing.assert_allclose(temperatures[:3509],
                             coordination.NORMAL_TEMPERATURE_START)
  np.testing.assert_allclose(temperatures[3509:],
                             coordination.SUBSTATE_TEMPERATURE_START)
  assert (coordination.SUBSTATE_TEMPERATURE_START >
          coordination.NORMAL_TEMPERATURE_START)
  assert config.temperature(0, 3508) == coordination.NORMAL_TEMPERATURE_START
  assert config.temperature(0, 3509) == coordination.SUBSTATE_TEMPERATURE_START
  late = config.temperatures(10**9)
  assert late[0] == pytest.approx(coordination.NORMAL_TEMPERATURE_END)
  assert late[-1] == pytest.approx(coordination.SUBSTATE_TEMPERATURE_END)


def test_scratch_has_one_temperature():
  config = coordination.ScratchConfig(alpha=0.1)
  temperatures = config.temperatures(123)
  np.testing.assert_allclose(temperatures, temperatures[0])
  assert config.temperature(123, 3600) == temperatures[0]


def test_learned_policy_is_greedy_on_the_learned_table():
  q_c = np.zeros((N_C, 9))
  q_c[3600, 7] = 1.0
  policy = coordination.get_coordination("learn").policy_from_tables({"learn": q_c})
  assert policy.state_space == "c"
  assert policy.act(None, None, 3600, np.random.default_rng(0)) == 7
  with pytest.raises(ValueError, match="state_c is None"):
    policy.act(0, 0, None, np.random.default_rng(0))


def test_policies_reject_bad_tables_and_states():
  q_g, q_r = _tables()
  with pytest.raises(ValueError, match=r"Q\^r has shape"):
    coordination.SumPolicy(q_g, np.zeros((10, 9)))
  q_bad = q_g.copy()
  q_bad[0, 0] = np.nan
  with pytest.raises(ValueError, match="NaN"):
    coordination.OnlyQgPolicy(q_bad)
  policy = coordination.SumPolicy(q_g, q_r)
  with pytest.raises(ValueError, match="state_r=11 out of range"):
    policy.action_values(0, 11, None)
  with pytest.raises(ValueError, match="takes no configuration"):
    coordination.get_coordination("sum").build(q_g, q_r, "only_enemy")


def test_policies_copy_their_tables():
  q_g, q_r = _tables()
  policy = coordination.OnlyQgPolicy(q_g)
  q_g[0, 4] = 9.0
  assert policy.action_values(0, None, None)[4] == 0.0


def test_soft_sum_draws_actions_by_eq6_over_the_summed_values():
  q_g, q_r = _tables()
  g, r = 4, 6
  q_g[g, :3] = [0.3, 0.2, 0.0]
  q_r[r, :3] = [-0.2, 0.0, 0.0]  # sums: 0.1, 0.2, 0.0, then 0.0 for a3..a8
  config = coordination.SoftSumConfig(temperature=0.1)
  policy = coordination.get_coordination("soft_sum").build(q_g, q_r, config)
  np.testing.assert_allclose(policy.action_values(g, r, None)[:3], [0.1, 0.2, 0.0])
  rng = np.random.default_rng(0)
  draws = np.bincount([policy.act(g, r, None, rng) for _ in range(20000)], minlength=9)
  expected = np.exp(policy.action_values(g, r, None) / 0.1)
  np.testing.assert_allclose(draws / draws.sum(), expected / expected.sum(), atol=0.01)
  cold = coordination.SoftSumPolicy(q_g, q_r, coordination.SoftSumConfig(1e-4))
  assert {cold.act(g, r, None, rng) for _ in range(200)} == {1}  # the greedy sum's action


def test_soft_sum_is_reproducible_through_its_generator_and_refuses_bad_temperatures():
  q_g, q_r = _tables()
  policy = coordination.SoftSumPolicy(q_g, q_r)
  assert policy.config.temperature == coordination.DEFAULT_SOFT_SUM_TEMPERATURE
  first = [policy.act(0, 0, None, np.random.default_rng(5)) for _ in range(3)]
  again = [policy.act(0, 0, None, np.random.default_rng(5)) for _ in range(3)]
  assert first == again
  for bad in (0.0, -1.0, float("inf")):
    with pytest.raises(ValueError, match="soft_sum temperature"):
      coordination.SoftSumConfig(bad)


def test_fixed_method_config_gives_each_method_the_configuration_it_takes():
  assert coordination.fixed_method_config("switch", switch_rule="enemy_seen") == (
      coordination.SWITCH_RULES["enemy_seen"])
  assert coordination.fixed_method_config("soft_sum", soft_sum_temperature=0.3) == (
      coordination.SoftSumConfig(0.3))
  for name in ("only_qg", "sum", "top_q", "min_worst"):
    assert coordination.fixed_method_config(name, switch_rule="enemy_seen") is None
  with pytest.raises(ValueError, match="unknown switch rule"):
    coordination.fixed_method_config("switch", switch_rule="nope")


# A memory design's tables: S^g and S^c grow by the design's size M, state s * M + m.

def test_eq12_on_a_memory_design_keeps_each_memory_value_apart():
  m_size = 2
  q_g, q_r = np.zeros((N_G * m_size, 9)), np.zeros((N_R, 9))
  q_g[261 * m_size + 1, 0] = 1.0  # ball lost left, goal code 0, memory 1
  q_g[288 * m_size + 1, 0] = 2.0  # ball lost right, goal code 0, memory 1
  q_r[5, 0] = -0.5
  q_c = coordination.get_coordination("learn").initial_table(q_g, q_r)
  assert q_c.shape == (N_C * m_size, 9)
  assert q_c[(261 * 11 + 5) * m_size + 1, 0] == pytest.approx(0.5)
  assert q_c[(261 * 11 + 5) * m_size + 0, 0] == pytest.approx(-0.5)  # Memory 0: Q^g 0.
  assert q_c[3514 * m_size + 1, 0] == pytest.approx(1.0)  # The substate's mean, memory 1.
  paper = coordination.learn_initial_table(q_g[1::m_size], q_r)
  np.testing.assert_array_equal(q_c[1::m_size], paper)  # Memory 1 alone is eq. 12.
  assert coordination.scratch_initial_table(q_g, q_r).shape == (N_C * m_size, 9)


def test_every_fixed_method_acts_on_a_memory_designs_tables():
  rng = np.random.default_rng(4)
  m_size = 2
  q_g, q_r = rng.normal(size=(N_G * m_size, 9)), rng.normal(size=(N_R, 9))
  lost_only = states.encode_g(states.BALL_LOST_LEFT, states.GOAL_LOST_LEFT)
  for name, spec in coordination.COORDINATIONS.items():
    if spec.learns:
      continue
    policy = spec.build(q_g, q_r, coordination.fixed_method_config(name))
    for g in (0, lost_only * m_size + 1, N_G * m_size - 1):
      action = policy.act(g, 5, None, np.random.default_rng(0))
      assert 0 <= action < 9
    with pytest.raises(ValueError, match="out of range"):
      policy.act(N_G * m_size, 5, None, np.random.default_rng(0))
  # The switch rule reads the percept of a memory state: state // M.
  switch = coordination.SwitchPolicy(q_g, q_r)
  large_enemy = states.visible_code(states.CENTER, states.LARGE)
  np.testing.assert_array_equal(switch.action_values(lost_only * m_size + 1, large_enemy, None),
                                q_r[large_enemy])
  np.testing.assert_array_equal(switch.action_values(1 * m_size + 1, large_enemy, None),
                                q_g[1 * m_size + 1])
  with pytest.raises(ValueError, match="neither the paper's 319 nor a memory design's multiple"):
    coordination.OnlyQgPolicy(np.zeros((320, 9)))


def test_learn_temperatures_on_a_memory_design_are_high_only_at_its_substates():
  config = coordination.LearnConfig(alpha=0.1, memory_size=2)
  temperatures = config.temperatures(0)
  assert temperatures.shape == (N_C * 2,)
  assert (temperatures[3509 * 2:] == config.substate_temperature.value(0)).all()
  assert (temperatures[:3509 * 2] == config.normal_temperature.value(0)).all()
  assert config.temperature(0, 3509 * 2 + 1) == config.substate_temperature.value(0)


def _random_tables(rng):
  """Every table a method can read, with ties: values on a coarse grid."""
  def table(n):
    return rng.integers(-2, 3, (n, 9)).astype(float)
  return {"qg": table(N_G), "qr": table(N_R), "learn": table(N_C), "scratch": table(N_C),
          "w_learning_wg": rng.normal(size=N_G), "w_learning_wr": rng.normal(size=N_R),
          "gm_sarsa_qg": table(N_G), "gm_sarsa_qr": table(N_R)}


@pytest.mark.parametrize("name", list(coordination.COORDINATIONS))
def test_acting_in_many_states_at_once_gives_the_actions_and_draws_of_one_by_one(name):
  """The tests decide for every deciding trial in one call: each trial's
  ties must come from its own generator, as they did one call at a time."""
  rng = np.random.default_rng(11)
  spec = coordination.get_coordination(name)
  policy = spec.policy_from_tables(_random_tables(rng))
  g, r, c = (rng.integers(0, n, 200) for n in (N_G, N_R, N_C))
  together = [np.random.default_rng([5, k]) for k in range(200)]
  alone = [np.random.default_rng([5, k]) for k in range(200)]
  actions = policy.act_many(g, r, c, together)
  assert actions.tolist() == [policy.act(int(a), int(b), int(d), gen)
                              for a, b, d, gen in zip(g, r, c, alone)]
  assert [gen.random() for gen in together] == [gen.random() for gen in alone]
  assert policy.act_many(g[:0], r[:0], c[:0], []).shape == (0,)
