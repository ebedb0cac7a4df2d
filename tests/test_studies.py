"""Each study runs end to end at a tiny size and writes its results file."""

import json

import numpy as np
import pytest

from mjsoccer import run_folder
from mjsoccer.learners import qtable_io
from mjsoccer.perception import states
from mjsoccer.studies import agreement
from mjsoccer.studies import boltzmann_sarsa
from mjsoccer.studies import ceiling
from mjsoccer.studies import dyna_qg
from mjsoccer.studies import easy_distance
from mjsoccer.studies import failure_episodes
from mjsoccer.studies import goalkeeper_probe
from mjsoccer.studies import hold_cap
from mjsoccer.studies import mc_improvement
from mjsoccer.studies import mc_policy_iteration
from mjsoccer.studies import memory_designs
from mjsoccer.studies import memory_projection
from mjsoccer.studies import mission_distances
from mjsoccer.studies import orbit_missions
from mjsoccer.studies import policy_gradient
from mjsoccer.studies import soft_sum_temperature
from mjsoccer.studies import stochastic_policies
from mjsoccer.studies import table_search
from mjsoccer.studies import w_learning_winners
from mjsoccer.training import config


def _results(folder, name="results.json"):
  return json.loads((folder / name).read_text())


@pytest.mark.slow
def test_hold_cap_tests_the_table_at_each_cap_and_start(tmp_path):
  assert hold_cap.main(["--caps", "5", "--trials", "2", "--num-envs", "2",
                        "--out", str(tmp_path)]) == 0
  rows = _results(tmp_path)["rows"]
  # The seeded trials: no goal from random starts, one of the two easy missions.
  assert [(row["cap"], row["start"], row["trials"], row["goals"]) for row in rows] == [
      (5, "random", 2, 0), (5, "easy 0.6 m", 2, 1)]


def test_a_bad_list_is_refused_with_its_value(capsys):
  with pytest.raises(SystemExit):
    hold_cap.main(["--caps", "ten"])
  assert "'ten' is not a comma list of integers" in capsys.readouterr().err


@pytest.mark.slow
def test_dyna_qg_learns_tests_and_reports_the_curve(tmp_path):
  assert dyna_qg.main(["--work", str(tmp_path / "run"), "--planning-sweeps", "1",
                       "--planning-interval", "200", "--qg-steps", "3000",
                       "--greedy-interval", "1500", "--greedy-trials", "2", "--test-trials", "1",
                       "--out", str(tmp_path)]) == 0
  result = _results(tmp_path, "sweeps1.json")
  assert result["planning_sweeps"] == 1 and result["greedy_curve"]
  assert result["rendered_random_starts"]["trials"] == 1
  # The learned table serves the next study as a run folder.
  assert easy_distance.main(["--run", str(tmp_path / "run"), "--seeds", "0",
                             "--distances", "0.3", "--trials", "2",
                             "--out", str(tmp_path / "easy")]) == 0
  assert [row["distance"] for row in _results(tmp_path / "easy")["rows"]] == [0.3]


def test_mission_distances_rates_each_policy_and_a_given_table(tmp_path):
  table = tmp_path / "q.npz"
  np.savez(table, q=np.random.default_rng(0).normal(size=(319, 9)))
  assert mission_distances.main(["--distances", "0.6", "--trials", "2", "--table", str(table),
                                 "--out", str(tmp_path)]) == 0
  [row] = _results(tmp_path)["rows"]
  # From 0.6 m the hand-written policies score both seeded missions, the random table one.
  assert row == {"distance": 0.6, "orbit": 100.0, "shadow": 100.0, "memoryless": 100.0,
                 "table": 50.0}


def _run_folder(folder, tables, **args):
  """A run folder holding random tables {name: (space, kind, columns)} of seed 0."""
  rng = np.random.default_rng(3)
  run_folder.qtables_dir(folder).mkdir(parents=True)
  (folder / "args.json").write_text(json.dumps(config.TrainArgs(seeds=(0,), **args).to_json()))
  for name, (space, kind, columns) in tables.items():
    qtable_io.save_qtable(run_folder.qtable_path(folder, name, 0),
                          rng.normal(size=(states.STATE_SPACE_SIZES[space], columns)),
                          space=space, kind=kind, hyperparameters={}, seed=0)
  return folder


@pytest.mark.slow
def test_soft_sum_temperature_tests_each_set_and_temperature(tmp_path):
  run = _run_folder(tmp_path / "run", {"qg": ("g", qtable_io.KIND_Q, 9),
                                       "qr": ("r", qtable_io.KIND_Q, 9)})
  assert soft_sum_temperature.main(["--run", str(run), "--trials", "2", "--temperatures", "0,0.1",
                                    "--out", str(tmp_path)]) == 0
  rows = _results(tmp_path)["rows"]
  assert [(row["test"], row["temperature"]) for row in rows] == [
      ("easy", 0.0), ("easy", 0.1), ("main", 0.0), ("main", 0.1)]
  assert all(row["trials"] == 2 for row in rows)


def test_w_learning_winners_reads_every_seed_and_refuses_a_run_without_tables(tmp_path, capsys):
  run = _run_folder(tmp_path / "run", {"w_learning_wg": ("g", qtable_io.KIND_W, 1),
                                       "w_learning_wr": ("r", qtable_io.KIND_W, 1)})
  # W^g rises over S^g from 0 to 1; W^r is 0.5 at s_r 0 and 1, 2 at s_r 2, -1 elsewhere:
  # Q^r wins every state pair of s_r 2, about half of s_r 0 and 1, none of the rest.
  w_g = np.linspace(0.0, 1.0, states.N_STATES_G)
  w_r = np.array([0.5, 0.5, 2.0] + [-1.0] * (states.N_STATES_R - 3))
  for name, space, values in (("w_learning_wg", "g", w_g), ("w_learning_wr", "r", w_r)):
    qtable_io.save_qtable(run_folder.qtable_path(run, name, 0), values[:, None], space=space,
                          kind=qtable_io.KIND_W, hyperparameters={}, seed=0)
  assert w_learning_winners.main(["--runs", str(run), "--out", str(tmp_path)]) == 0
  [row] = _results(tmp_path)["rows"]
  half = float(np.mean(w_g < 0.5))
  assert row["seed"] == 0 and row["r_chooses"] == round((1 + 2 * half) / states.N_STATES_R, 4)
  assert list(row["r_chooses_by_s_r"].values()) == [round(half, 3)] * 2 + [1.0] + [0.0] * (
      states.N_STATES_R - 3)
  assert list(row["r_chooses_by_s_r"]) == [states.state_label("r", r) for r in range(states.N_STATES_R)]
  with pytest.raises(SystemExit):
    w_learning_winners.main(["--runs", str(tmp_path / "empty"), "--out", str(tmp_path)])
  assert "has no W-learning tables" in capsys.readouterr().err


@pytest.mark.slow
def test_mc_improvement_collects_returns_and_tests_both_tables(tmp_path):
  assert mc_improvement.main(["--steps", "600", "--seeds", "0", "--test-trials", "2",
                              "--num-envs", "4", "--out", str(tmp_path)]) == 0
  result = _results(tmp_path)
  assert set(result["tests"]) == {"table", "mc_improved"}
  assert all(row["trials"] == 2 for row in result["tests"].values())
  # 600 steps are too few for a return to beat the table anywhere: the table is
  # unchanged, and so is its test on the same trials.
  assert result["states_changed"] == 0
  assert result["tests"]["mc_improved"] == result["tests"]["table"]


def test_the_mc_improvement_keeps_the_table_where_a_pair_was_rarely_tried():
  from mjsoccer.baselines import state_policy
  sums = np.zeros((states.N_STATES_G, 9))
  counts = np.zeros_like(sums)
  counts[5, 2] = mc_improvement.MIN_COUNT  # Tried often enough, and the best there.
  sums[5, 2] = 10.0
  counts[6, 3] = mc_improvement.MIN_COUNT - 1  # Too rarely.
  sums[6, 3] = 100.0
  improved = mc_improvement.improved_table(sums, counts)
  table = state_policy.memoryless_table()
  assert improved[5] == 2 and improved[6] == table[6]
  assert (np.delete(improved, 5) == np.delete(table, 5)).all()


@pytest.mark.slow
def test_mc_policy_iteration_reports_each_iteration(tmp_path):
  assert mc_policy_iteration.main(["--iterations", "2", "--trials", "2",
                                   "--out", str(tmp_path)]) == 0
  rows = _results(tmp_path, "tau0.05_eta0.5.json")["rows"]
  assert [row["iteration"] for row in rows] == [0, 1] and all(row["trials"] == 2 for row in rows)


@pytest.mark.slow
def test_memory_projection_tests_four_policies_per_variant(tmp_path):
  assert memory_projection.main(["--variants", "goal_front_0.30", "--fit-trials", "2",
                                 "--test-trials", "1", "--out", str(tmp_path)]) == 0
  rows = _results(tmp_path)["rows"]
  assert [row["variant"] for row in rows] == ["goal_front_0.30"] * 4
  assert rows[3]["policy"] == "projected orbit (memoryless)" and "states_used" in rows[3]


def test_memory_projection_refuses_an_unknown_variant(capsys):
  with pytest.raises(SystemExit):
    memory_projection.main(["--variants", "default,ball_huge"])
  assert "unknown variant 'ball_huge'" in capsys.readouterr().err


@pytest.mark.slow
def test_stochastic_policies_rates_a_runs_tables_greedy_and_by_eq6(tmp_path):
  run = _run_folder(tmp_path / "run", {"qg": ("g", qtable_io.KIND_Q, 9)})
  assert stochastic_policies.main(["--run", str(run), "--seeds", "0", "--trials", "2",
                                   "--parts", "q", "--out", str(tmp_path)]) == 0
  policies = [row["policy"] for row in _results(tmp_path)["rows"]]
  assert policies == ["Q^g seed 0, greedy"] + [
      f"Q^g seed 0, eq. 6, T={t}" for t in stochastic_policies.TEMPERATURES]


def test_stochastic_policies_needs_a_run_for_the_q_part(capsys):
  with pytest.raises(SystemExit):
    stochastic_policies.main(["--parts", "q"])
  assert "give --run RUN_DIR" in capsys.readouterr().err


@pytest.mark.slow
def test_goalkeeper_probe_tests_each_method_against_each_enemy(tmp_path):
  run = _run_folder(tmp_path / "run", {"qg": ("g", qtable_io.KIND_Q, 9)}, eval_trials=2,
                    time_limit_steps=200)
  assert goalkeeper_probe.main(["--run", str(run), "--methods", "still,only_qg",
                                "--enemies", "goalkeeper,static", "--out", str(tmp_path)]) == 0
  rows = _results(tmp_path)["rows"]
  assert [(row["method"], row["enemy"]) for row in rows] == [
      ("still", "goalkeeper"), ("still", "static"), ("only_qg", "goalkeeper"),
      ("only_qg", "static")]
  assert all("keeper_in_place_share" in row for row in rows if row["enemy"] == "goalkeeper")


@pytest.mark.slow
def test_failure_episodes_screens_the_trials_and_writes_its_index(tmp_path, capsys):
  run = _run_folder(tmp_path / "run", {"qg": ("g", qtable_io.KIND_Q, 9),
                                       "qr": ("r", qtable_io.KIND_Q, 9)},
                    eval_trials=2, time_limit_steps=60)
  assert failure_episodes.main(["--run", str(run), "--methods", "sum", "--trials", "2",
                                "--out", str(tmp_path / "episodes")]) == 0
  recorded = json.loads((tmp_path / "episodes" / "episodes.json").read_text())
  for episode in recorded:  # Each kept one: sum missed where only_qg shot, on camera.
    assert not episode["success"] and episode["contrast"]["success"]
    name = f"sum_seed{episode['seed']}_trial{episode['trial']}"
    for suffix in (".rrd", ".mp4", "_strip.png"):
      assert (tmp_path / "episodes" / f"{name}{suffix}").stat().st_size > 0
  with pytest.raises(SystemExit):
    failure_episodes.main(["--run", str(run), "--methods", "magic", "--out", str(tmp_path)])
  assert "lacks methods ['magic']" in capsys.readouterr().err


@pytest.mark.slow
def test_boltzmann_sarsa_learns_tests_and_saves_a_table_mission_distances_reads(tmp_path):
  assert boltzmann_sarsa.main([
      "--steps", "400", "--eval-every", "200", "--alpha", "0.1", "--gamma", "0.99",
      "--trace-lambda", "0.9", "--temperature", "0.05", "--num-envs", "4", "--eval-trials", "2",
      "--time-limit", "100", "--out", str(tmp_path)]) == 0
  name = "sarsa_expected_zero_lem_0.05_0"
  rows = _results(tmp_path, f"{name}.json")["rows"]
  # A test at 0, 200 and 400 steps; the seeded run's training trials and rates.
  assert [(row["steps"], row.get("trials"), row.get("train_rate"), row["eval_085"])
          for row in rows] == [(0, None, None, 0.0), (200, 0, None, 0.0), (400, 4, 25.0, 100.0)]
  table = np.load(tmp_path / f"{name}.npz")["q"]
  assert table.shape == (states.N_STATES_G, 9) and np.abs(table).sum() > 0  # It learned.
  assert mission_distances.main(["--distances", "0.6", "--trials", "1", "--table",
                                 str(tmp_path / f"{name}.npz"), "--temperature", "0.05",
                                 "--out", str(tmp_path / "md")]) == 0


@pytest.mark.slow
def test_policy_gradient_learns_and_saves_its_policy(tmp_path):
  mode = "natural"
  assert policy_gradient.main([
      "--steps", "400", "--eval-every", "200", "--alpha", "0.05", "--beta", "0.05",
      "--gamma", "0.998", "--mode", mode, "--init", "hand", "--num-envs", "4",
      "--eval-trials", "2", "--time-limit", "100", "--out", str(tmp_path)]) == 0
  name = f"pg_{mode}_lem_0"
  rows = _results(tmp_path, f"{name}.json")["rows"]
  assert [(row["steps"], row.get("trials"), row.get("train_rate")) for row in rows] == [
      (0, None, None), (200, 2, 100.0), (400, 4, 75.0)]
  saved = np.load(tmp_path / f"{name}.npz")
  assert saved["theta"].shape == saved["q"].shape == (states.N_STATES_G, 9)


@pytest.mark.slow
def test_ceiling_collects_solves_and_tests_a_round(tmp_path):
  assert ceiling.main(["--work", str(tmp_path), "--out", str(tmp_path / "report"),
                       "--rounds", "1", "--steps-per-round", "800",
                       "--workers", "1", "--num-envs", "4", "--batched-test-trials", "2",
                       "--rendered-test-trials", "1", "--collect-time-limit-steps", "100",
                       "--test-time-limit-steps", "100"]) == 0
  [entry] = json.loads((tmp_path / "ceiling.json").read_text())["rounds"]
  assert entry["test"] and (tmp_path / "q_round0.npz").exists()
  assert _results(tmp_path / "report")["rounds"] == [entry]  # The summary, apart from the tables.


@pytest.mark.slow
def test_table_search_tries_candidates_and_tests_the_winner(tmp_path):
  assert table_search.main(["--work", str(tmp_path), "--out", str(tmp_path / "report"),
                            "--generations", "1", "--search-trials", "2",
                            "--test-trials", "2", "--rendered-test-trials", "1",
                            "--time-limit-steps", "200"]) == 0
  search = json.loads((tmp_path / "search.json").read_text())
  # Generation 0 and the one mutation tried, each scoring none of the 2 search
  # trials; the winner's test scores one of 2 batched trials and the rendered one.
  assert [(entry["generation"], entry["goals"]) for entry in search["history"]] == [(0, 0), (1, 0)]
  assert search["best_goals"] == 0
  assert search["test"]["batched"] == {"trials": 2, "goals": 1, "shoot_rate": 50.0,
                                       "steps_to_shoot": 131.0}
  assert (search["test"]["rendered"]["trials"], search["test"]["rendered"]["goals"]) == (1, 1)
  assert (tmp_path / "best_table.npz").exists()
  assert _results(tmp_path / "report")["test"] == search["test"]


@pytest.mark.slow
def test_memory_designs_reports_states_and_the_ceiling_proxy(tmp_path):
  assert memory_designs.main(["--designs", "paper,clock,bit", "--fit-trials", "2",
                              "--test-trials", "2", "--qg-steps", "0", "--work", str(tmp_path),
                              "--out", str(tmp_path / "report")]) == 0
  designs = _results(tmp_path / "report")["designs"]
  assert designs["paper"]["n_states_g"] == states.N_STATES_G
  assert designs["clock"]["n_states_g"] == designs["bit"]["n_states_g"] == 2 * states.N_STATES_G
  # The orbit read through each design's states, on the 2 seeded trials: the
  # clock's reading scores once, the paper's and the bit's never.
  assert {name: row["orbit_proxy"]["goals"] for name, row in designs.items()} == {
      "paper": 0, "clock": 1, "bit": 0}


@pytest.mark.slow
def test_agreement_compares_still_scenes_and_trajectories(tmp_path):
  assert agreement.main(["--scenes", "4", "--trajectory-steps", "10", "--designs", "clock",
                         "--out", str(tmp_path)]) == 0
  assert _results(tmp_path)


@pytest.mark.slow
def test_orbit_missions_learns_from_the_orbits_starts_and_reports(tmp_path):
  assert orbit_missions.main(["--steps", "1500", "--fit-trials", "6", "--test-trials", "2",
                              "--bank-trials", "2", "--window", "2", "--work", str(tmp_path),
                              "--out", str(tmp_path / "report")]) == 0
  result = _results(tmp_path / "report")
  assert [point["step"] for point in result["curve"]] == [500, 1000, 1500]
  assert set(result["greedy_on_mission_starts"]) == {"60", "200", "455", "1000"}
  assert result["from_random_starts"]["goals"]["trials"] == 2
  assert (tmp_path / "bank_6.npz").exists() and (tmp_path / "q.npy").exists()


def test_avoidance_speeds_and_the_privileged_avoider_turn_away():
  from mjsoccer.studies import avoidance
  figures = avoidance.speeds(steps=45)
  assert figures["robot"] == figures["enemy"]  # the same robot, the same motors
  assert 0.2 < figures["robot"]["straight"]["speed_m_s"] < 0.3
  assert abs(figures["robot"]["spin"]["turn_deg_s"]) > abs(figures["robot"]["arc"]["turn_deg_s"])
  # The enemy dead behind a robot facing +x at the middle: drive straight on (action 8);
  # dead ahead: spin.
  robot, ahead, behind = (np.array([[0.0, 0.0, 0.0]]), np.array([[0.3, 0.0, 0.0]]),
                          np.array([[-0.3, 0.0, 0.0]]))
  assert avoidance.privileged_actions(robot, behind).tolist() == [8]
  assert avoidance.privileged_actions(robot, ahead).tolist() in ([2], [6])
  # At the right wall, an enemy behind: turn back in rather than into the wall.
  at_wall = np.array([[0.9, 0.0, 0.0]])
  assert avoidance.privileged_actions(at_wall, np.array([[0.6, 0.0, 0.0]])).tolist() != [8]


def test_coordination_readings_share_only_the_tables_a_reading_cannot_change(tmp_path):
  from mjsoccer.studies import coordination_readings as readings
  args = readings.ReadingsArgs(work=str(tmp_path), seeds=(0,), readings=("cost_onset",))
  default, onset = (readings.train_args(args, name) for name in ("paper", "cost_onset"))
  assert onset.collision_cost == "onset" and default.collision_cost == "step"
  # The run's default is now the onset cost; the readings still build on the per-step one.
  assert config.TrainArgs().collision_cost == "onset"
  assert readings.train_args(args, "scale_range").collision_cost == "step"
  assert default.states == ("paper",) and default.gap_trials == 0
  assert readings.READINGS["cost_onset"].shares == ("qg",)
  with pytest.raises(RuntimeError, match="qg of seed 0 is not finished"):
    readings.share_tables(default, onset, ("qg",))
  run_folder.qtables_dir(default.out).mkdir(parents=True)
  qtable_io.save_qtable(run_folder.qtable_path(default.out, "qg", 0),
                        np.ones((states.N_STATES_G, 9)), space="g", hyperparameters={}, seed=0)
  run_folder.phase_dir(default.out, "qg", 0).mkdir(parents=True)
  for path in (run_folder.curve_path, run_folder.done_path):
    path(default.out, "qg", 0).write_text("{}")
  readings.share_tables(default, onset, ("qg",))
  assert run_folder.qtable_path(onset.out, "qg", 0).read_bytes() == \
      run_folder.qtable_path(default.out, "qg", 0).read_bytes()
  assert run_folder.done_path(onset.out, "qg", 0).exists()
  assert not run_folder.qtable_path(onset.out, "qr", 0).exists()
  with pytest.raises(ValueError, match="unknown reading"):
    readings.ReadingsArgs(readings=("sarsa",))
  # A reading runs after the one it copies from.
  assert readings._in_order(("onset_scale_range", "scale_range")) == [
      "paper", "cost_onset", "onset_scale_range", "scale_range"]
