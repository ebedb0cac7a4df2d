"""The scale report: value ranges over visited states, which table a policy
follows, and the run's report on tables whose figures are known."""

import json

import numpy as np
import pytest

from mjsoccer import files
from mjsoccer import run_folder
from mjsoccer.learners import coordination
from mjsoccer.learners import holding
from mjsoccer.learners import qtable_io
from mjsoccer.learners import scales
from mjsoccer.perception import states
from mjsoccer.training import config
from mjsoccer.training import evaluation
from mjsoccer.training import factories
from mjsoccer.training import scale_report


def test_value_range_reads_only_the_visited_pairs():
  q = np.zeros((4, 9))
  q[0, 0], q[0, 1], q[1, 2], q[3, 3] = 2.0, -5.0, 0.5, 100.0  # state 3 never visited
  visits = np.zeros((4, 9), np.int64)
  visits[0, 0] = visits[1, 2] = visits[2, 4] = 1
  figures = scales.value_range(q, visits)
  # The visited pairs hold 2.0, 0.5, 0.0: the -5.0 of state 0 was not visited.
  assert figures == dict(states=3, min=0.0, max=2.0, median_largest=0.5)
  assert scales.value_range(q, np.zeros_like(visits))["states"] == 0
  assert scales.value_range(q, None)["states"] is None
  with pytest.raises(ValueError, match="shape"):
    scales.value_range(q, visits[:3])


def test_greedy_shares_share_ties_out():
  values = np.array([[1.0, 1.0, 0.0], [0.0, 2.0, 0.0]])
  q_r = np.array([[0.0, -1.0, -1.0], [0.0, 0.0, -1.0]])  # best: {0}, {0, 1}
  q_g = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])  # best: {1}, {2}
  figures = scales.greedy_shares(values, q_g, q_r)
  # Row 0: greedy {0, 1}, half on Q^r's {0} and half on Q^g's {1}; row 1: greedy {1}.
  assert figures == dict(states=2, qr=pytest.approx(0.75), qg=pytest.approx(0.25))
  assert scales.greedy_shares(np.zeros((0, 3)), q_g, q_r) == dict(states=0, qr=None, qg=None)


def test_informative_pairs_need_a_seen_enemy_and_a_choice():
  q_r = np.zeros((states.N_STATES_R, 9))
  q_r[0, 1] = -1.0
  q_r[states.ENEMY_LOST_LEFT, 1] = -1.0
  np.testing.assert_array_equal(
      scales.informative_pairs(q_r, np.array([0, 1, states.ENEMY_LOST_LEFT])),
      [True, False, False])


def test_combined_pairs_map_a_designs_rows_and_skip_substates():
  size = 2
  visits = np.zeros((states.N_STATES_C * size, 9), np.int64)
  c = 5 * states.N_STATES_R + 3  # g 5, r 3
  visits[c * size + 1, 0] = 1  # memory value 1
  visits[states.N_STATES_PRODUCT * size, 0] = 1  # an occluded substate
  index, g, r = scales.combined_pairs(visits, size)
  assert index.tolist() == [c * size + 1] and g.tolist() == [5 * size + 1] and r.tolist() == [3]


def test_the_learner_counts_each_real_update_of_a_pair():
  args = config.TrainArgs(replay_updates=4)
  learner = factories.make_learner(args, "qr", np.zeros((states.N_STATES_R, 9)),
                                   np.random.default_rng(0))
  held = holding.HeldBatch(env=np.arange(3), state=np.array([2, 2, 4]),
                           action=np.array([1, 1, 0]), hold_return=np.array([-1.0, 0.0, 0.0]),
                           steps=np.ones(3, np.int64), bootstrap=np.full(3, 0.1))
  learner.update(held, np.array([3, 3, 3]), np.zeros(3, bool))
  expected = np.zeros((states.N_STATES_R, 9), np.int64)
  expected[2, 1], expected[4, 0] = 2, 1  # the replays (4 per update) are not counted
  np.testing.assert_array_equal(learner.visits, expected)


def _save(out, name, seed, values, visits, space):
  qtable_io.save_qtable(run_folder.qtable_path(out, name, seed), values, space=space,
                        hyperparameters={}, seed=seed, visits=visits)


def test_the_run_report_on_tables_whose_figures_are_known(tmp_path):
  args = config.TrainArgs(out=str(tmp_path), seeds=(0,), states=("paper",),
                          methods=("only_qg", "sum", "learn"))
  run_folder.qtables_dir(tmp_path).mkdir(parents=True)
  # Q^g: 0.04 for action 1 in g 7, else 0; Q^r: in r 0 (enemy seen) action 1 costs -1.
  q_g = np.zeros((states.N_STATES_G, 9))
  q_g[7, 1] = 0.04
  q_r = np.zeros((states.N_STATES_R, 9))
  q_r[0, 1] = -1.0
  q_r[0, 2] = 0.5
  visits_g = np.zeros_like(q_g, np.int64)
  visits_g[7, :] = 3
  visits_r = np.zeros_like(q_r, np.int64)
  visits_r[0, :] = 1
  _save(tmp_path, "qg", 0, q_g, visits_g, "g")
  _save(tmp_path, "qr", 0, q_r, visits_r, "r")
  # learn ends preferring Q^g's action 1 in the product state (7, 0).
  q_c = coordination.learn_initial_table(q_g, q_r)
  c = 7 * states.N_STATES_R
  q_c[c, 1] = 9.0
  visits_c = np.zeros_like(q_c, np.int64)
  visits_c[c, 1] = 1
  _save(tmp_path, "learn", 0, q_c, visits_c, "c")
  # sum decided in (7, 0) ten times and in (7, lost) once (not informative).
  for test in evaluation.tests_run(args):
    pairs = np.zeros((states.N_STATES_G, states.N_STATES_R), np.int64)
    pairs[7, 0], pairs[7, states.ENEMY_LOST_LEFT] = 10, 1
    path = evaluation.decisions_path(run_folder.eval_path(tmp_path, "sum", 0, test))
    path.parent.mkdir(parents=True, exist_ok=True)
    files.write_npz_atomic(path, pairs=pairs)

  report = scale_report.measure(args)
  entry = report["paper"]["0"]
  assert entry["qg"] == dict(states=1, min=0.0, max=0.04, median_largest=0.04)
  assert entry["qr"] == dict(states=1, min=-1.0, max=0.5, median_largest=1.0)
  # Eq. 10 in (7, 0): 0 + 0.04 - 1 + 0.5: action 2 (Q^r's best), not Q^g's action 1.
  for test in evaluation.tests_run(args):
    assert entry["sum"][test] == dict(states=1, qr=1.0, qg=0.0)
  assert entry["learn"]["start"]["shares"] == dict(states=1, qr=1.0, qg=0.0)
  assert entry["learn"]["shares"] == dict(states=1, qr=0.0, qg=1.0)
  assert entry["learn"]["range"]["max"] == 9.0
  text = "\n".join(scale_report.markdown(report))
  assert "| Q^g | 1 | 0.04 | 0 | 0.04 |" in text
  assert "| sum, main test | 1 | 100 | 0 |" in text
  assert "| learn, learned | 1 | 0 | 100 |" in text
  json.dumps(report)  # results.json holds it as it is


def test_table_scales_and_q_r_on_q_g_s_scale():
  q_g = np.zeros((3, 9))
  q_g[0, 0], q_g[1, 1] = 0.06, 0.02
  visits_g = np.zeros((3, 9), np.int64)
  visits_g[0, 0] = visits_g[0, 3] = visits_g[1, 1] = 1  # states 0 and 1; state 2 never
  q_r = np.zeros((3, 9))
  q_r[0, :] = -3.0
  q_r[0, 4] = 0.0
  visits_r = np.ones((3, 9), np.int64)
  assert scales.table_scale(q_g, visits_g, "range") == pytest.approx(0.06)
  assert scales.table_scale(q_g, visits_g, "spread") == pytest.approx(0.04)  # (0.06 + 0.02) / 2
  assert scales.table_scale(q_r, visits_r, "range") == pytest.approx(3.0)
  assert scales.table_scale(q_r, visits_r, "spread") == pytest.approx(1.0)  # (3 + 0 + 0) / 3
  np.testing.assert_allclose(scales.on_goal_scale(q_g, visits_g, q_r, visits_r, "range"),
                             q_r * 0.02)
  np.testing.assert_allclose(scales.on_goal_scale(q_g, visits_g, q_r, visits_r, "spread"),
                             q_r * 0.04)
  np.testing.assert_array_equal(scales.on_goal_scale(q_g, None, q_r, None, "none"), q_r)
  with pytest.raises(ValueError, match="without visit counts.*coord_scale 'none'"):
    scales.on_goal_scale(q_g, None, q_r, visits_r, "range")
  with pytest.raises(ValueError, match="do not differ"):
    scales.table_scale(np.zeros((3, 9)), visits_r, "spread")
  with pytest.raises(ValueError, match="coord_scale 'both' is unknown"):
    scales.on_goal_scale(q_g, visits_g, q_r, visits_r, "both")


def test_a_scaled_run_refuses_tables_without_visits_and_names_them(tmp_path):
  args = config.TrainArgs(out=str(tmp_path), coord_scale="range")
  run_folder.qtables_dir(tmp_path).mkdir(parents=True)
  _save(tmp_path, "qg", 0, np.ones((states.N_STATES_G, 9)), None, "g")
  _save(tmp_path, "qr", 0, np.ones((states.N_STATES_R, 9)), None, "r")
  with pytest.raises(ValueError, match="qg_seed0.npz and qr_seed0.npz: Q\\^g was saved without"):
    factories.load_pair(args, "paper", 0)
  sum_policy = evaluation.build_policy(config.TrainArgs(out=str(tmp_path)), "sum", 0)
  assert sum_policy.action_values(0, 0, None).tolist() == [2.0] * 9  # 'none' reads no visits


def test_a_scaled_run_reports_the_sum_it_acted_on(tmp_path):
  args = config.TrainArgs(out=str(tmp_path), seeds=(0,), states=("paper",),
                          methods=("only_qg", "sum"), coord_scale="range")
  run_folder.qtables_dir(tmp_path).mkdir(parents=True)
  q_g = np.zeros((states.N_STATES_G, 9))
  q_g[7, 1] = 0.04
  q_r = np.zeros((states.N_STATES_R, 9))
  q_r[0, 1], q_r[0, 2], q_r[1, 5] = -1.0, 0.5, -3.0  # range 3.5 over the visited r 0, 1
  visits_g, visits_r = np.zeros_like(q_g, np.int64), np.zeros_like(q_r, np.int64)
  visits_g[7, :] = visits_r[:2, :] = 1
  _save(tmp_path, "qg", 0, q_g, visits_g, "g")
  _save(tmp_path, "qr", 0, q_r, visits_r, "r")
  for test in evaluation.tests_run(args):
    pairs = np.zeros((states.N_STATES_G, states.N_STATES_R), np.int64)
    pairs[7, 0] = 4
    path = evaluation.decisions_path(run_folder.eval_path(tmp_path, "sum", 0, test))
    path.parent.mkdir(parents=True, exist_ok=True)
    files.write_npz_atomic(path, pairs=pairs)
  entry = scale_report.measure(args)["paper"]["0"]
  assert entry["qr_factor"] == pytest.approx(0.04 / 3.5)
  # On one scale, in (7, 0): action 1 is 0.04 - 0.0114, action 2 is 0.5 * 0.0114: Q^g's wins.
  assert entry["sum"]["main"] == dict(states=1, qr=0.0, qg=1.0)
  policy = evaluation.build_policy(args, "sum", 0)
  assert int(np.argmax(policy.action_values(7, 0, None))) == 1  # the policy the tests ran
