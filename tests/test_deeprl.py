"""python -m mjsoccer.deeprl: the agents train, resume exactly and report as training does."""

import builtins
import dataclasses
import json
import pathlib

import pytest
import torch

from mjsoccer.deeprl import __main__ as deeprl_main
from mjsoccer.deeprl import agents
from mjsoccer.deeprl import evaluate
from mjsoccer.deeprl import learn
from mjsoccer.deeprl.config import DeepArgs
from mjsoccer.training import results_json

TINY = dict(steps=2000, seeds=(0,), num_envs=8, checkpoint_steps=1024, test_trials=2,
            time_limit_steps=60, train_time_limit_steps=60, n_bootstrap=50, greedy_trials=3)


@pytest.mark.slow
@pytest.mark.parametrize("algo, observation, task", [
    ("ppo", "features", "shoot"), ("dqn", "state", "shoot"), ("recurrent_ppo", "features", "shoot"),
    ("recurrent_ppo", "state", "shoot_avoid")])  # The last: the LSTM's one-hot lookup.
def test_each_agent_trains_tests_and_writes_results_in_the_runs_layout(tmp_path, algo,
                                                                       observation, task):
  args = DeepArgs(out=str(tmp_path), algo=algo, observation=observation, task=task, **TINY)
  path = deeprl_main.run(args)
  results = json.loads(path.read_text())
  row = f"{algo}_{observation}"
  assert list(results["methods"]) == [row] and results["methods"][row]["n_trials"] == 2
  assert list(results["extra"]["tables"]["easy"]["summary"]) == [row]
  training = results["extra"]["training"]["0"]
  assert training["control_steps"] >= 2000 and training["curve"]
  assert results["extra"]["wall_time"]["total_s"] > 0
  text = (tmp_path / "results.md").read_text()
  assert f"`{row}`" in text
  trained = training["control_steps"]  # Whole rollouts: as run, and what was asked beside it.
  assert f"1 seed x {trained:,} control steps" in text
  assert "> **A smoke run** (2 test trials per seed and 1 seed)" in text
  assert ("(asked: 2,000;" in text) == (trained != 2000)


@pytest.mark.slow
@pytest.mark.parametrize("task", ["shoot", "shoot_avoid"])  # shoot_avoid: the enemy's draws too.
def test_a_resumed_run_reaches_the_same_agent(tmp_path, task):
  args = DeepArgs(algo="ppo", observation="features", task=task, **TINY)
  learn.train_seed(args, tmp_path / "whole", 0)
  learn.train_seed(args, tmp_path / "resumed", 0, max_chunks=1)  # Interrupted after one.
  assert not (learn.seed_dir(tmp_path / "resumed", 0) / "done.json").exists()
  learn.train_seed(args, tmp_path / "resumed", 0)
  whole, resumed = (agents.load_model(args, learn.model_path(tmp_path / name, 0), None)
                    .policy.state_dict() for name in ("whole", "resumed"))
  assert all(torch.equal(whole[key], resumed[key]) for key in whole)
  curves = [json.loads((learn.seed_dir(tmp_path / name, 0) / "progress.json").read_text())["curve"]
            for name in ("whole", "resumed")]
  assert len(curves[0]) == 2 and curves[0] == curves[1]  # The same trials, goals and tests.


@pytest.mark.slow
def test_a_kill_before_a_checkpoints_progress_resumes_the_previous_checkpoint(tmp_path,
                                                                          monkeypatch):
  args = DeepArgs(algo="ppo", observation="features", **TINY)
  learn.train_seed(args, tmp_path / "whole", 0)
  write_json = learn.files.write_json_atomic
  saves = []

  def killed_before_the_second_progress(path, value):
    if pathlib.Path(path).name == "progress.json":
      saves.append(path)
      if len(saves) == 2:  # The agent of chunk 2 is on disk; its progress is not.
        raise KeyboardInterrupt
    return write_json(path, value)
  monkeypatch.setattr(learn.files, "write_json_atomic", killed_before_the_second_progress)
  with pytest.raises(KeyboardInterrupt):
    learn.train_seed(args, tmp_path / "resumed", 0)
  monkeypatch.setattr(learn.files, "write_json_atomic", write_json)
  learn.train_seed(args, tmp_path / "resumed", 0)  # From chunk 1's checkpoint, whole.
  whole, resumed = (agents.load_model(args, learn.model_path(tmp_path / name, 0), None)
                    .policy.state_dict() for name in ("whole", "resumed"))
  assert all(torch.equal(whole[key], resumed[key]) for key in whole)


@pytest.mark.slow
def test_the_greedy_curve_tests_each_checkpoint_without_changing_the_training(tmp_path):
  with_curve = DeepArgs(algo="dqn", observation="state", **TINY)
  without = DeepArgs(algo="dqn", observation="state", **(TINY | dict(greedy_trials=0)))
  learn.train_seed(with_curve, tmp_path / "curve", 0)
  learn.train_seed(without, tmp_path / "plain", 0)
  curve = json.loads((learn.seed_dir(tmp_path / "curve", 0) / "progress.json").read_text())["curve"]
  assert len(curve) >= 2
  # The last point is the saved agent's test: a fresh test of it gives the same rates.
  final = agents.load_model(with_curve, learn.model_path(tmp_path / "curve", 0), None)
  retest = evaluate.GreedyCurve(with_curve, 0)
  assert retest.point(final) == {key: curve[-1][key] for key in ("greedy_shoot_rate",
                                                                 "greedy_easy_shoot_rate")}
  with torch.no_grad():  # An agent that always drives straight ahead (action 8)...
    last = final.q_net.q_net[-1]
    last.weight.zero_()
    last.bias.copy_(torch.eye(9)[8])
  # ... scores the 3 easy missions (the ball near the goal, the robot behind it), not the others.
  assert retest.point(final) == {"greedy_shoot_rate": 0.0, "greedy_easy_shoot_rate": 100.0}
  retest.close()
  plain = json.loads((learn.seed_dir(tmp_path / "plain", 0) / "progress.json").read_text())
  assert all("greedy_shoot_rate" not in point for point in plain["curve"])
  models = (agents.load_model(with_curve, learn.model_path(tmp_path / name, 0), None)
            .policy.state_dict() for name in ("curve", "plain"))
  first, second = models
  assert all(torch.equal(first[key], second[key]) for key in first)


def test_bad_options_are_refused_naming_the_value(capsys):
  with pytest.raises(SystemExit):
    deeprl_main.parse_args(["--algo", "sac"])
  assert "unknown algo 'sac'; choose one of: ppo, recurrent_ppo, dqn" in capsys.readouterr().err
  with pytest.raises(SystemExit):
    deeprl_main.parse_args(["--steps", "many"])
  assert "--steps 'many'" in capsys.readouterr().err


def test_the_default_folder_and_row_name_the_agent():
  args = deeprl_main.parse_args(["--algo", "dqn", "--observation", "state", "--design",
                                 "clock_near"])
  assert args.row == "dqn_state@clock_near" and args.steps == 300_000
  assert args.out == "runs/deeprl-dqn_state-clock_near-shoot-300000"


def test_a_missing_deep_extra_is_named_with_its_install_command(monkeypatch, tmp_path):
  real_import = builtins.__import__

  def without_torch(name, *args, **kwargs):
    if name == "torch":
      raise ImportError("no torch", name="torch")
    return real_import(name, *args, **kwargs)
  monkeypatch.setattr(builtins, "__import__", without_torch)
  with pytest.raises(RuntimeError, match=r'torch is missing\): pip install -e "\.\[deep\]"'):
    deeprl_main.run(DeepArgs(out=str(tmp_path), **TINY))


def test_the_curriculum_promotes_on_its_cohort_and_forgets_cut_trials():
  curriculum = learn.MissionCurriculum()
  assert [curriculum.start(i) for i in range(20)] == [0.35] * 20
  curriculum.abandon()  # A reset cuts those 20 trials: the cohort refills.
  assert curriculum.state()["started"] == 0 and curriculum.state()["members"] == []
  for i in range(20):
    curriculum.start(i)
  for i in range(20):
    curriculum.record(i, True)
  assert curriculum.start(0) == pytest.approx(0.6)
  assert learn.MissionCurriculum(curriculum.state()).state() == curriculum.state()


@pytest.mark.slow
def test_the_comparison_study_tabulates_the_agents_and_plots_their_experience(tmp_path, capsys):
  from mjsoccer.studies import deep_comparison
  deeprl_main.run(DeepArgs(out=str(tmp_path / "ppo"), algo="ppo", observation="features",
                           **(TINY | dict(seeds=(0, 1)))))
  (tmp_path / "train").mkdir()
  (tmp_path / "train" / "args.json").write_text(json.dumps(
      dict(greedy_trials=8, greedy_interval=1000, qg_steps=1000)))
  tabular = tmp_path / "train" / "phases" / "qg"
  for seed in (0, 1):
    (tabular / f"seed{seed}").mkdir(parents=True)
    (tabular / f"seed{seed}" / "curve.json").write_text(json.dumps([
        dict(step=1000, greedy_shoot_rate=0.0, greedy_easy_shoot_rate=40.0),
        dict(step=900, trials=3, shoot_rate=50.0)]))  # A behaviour point: not drawn.
  assert deep_comparison.main(["--deep", str(tmp_path / "ppo"), "--tabular",
                               str(tmp_path / "train"), "--out", str(tmp_path / "out")]) == 0
  [row] = json.loads((tmp_path / "out" / "results.json").read_text())["rows"]
  assert (row["agent"], row["task"], row["seeds"]) == ("ppo_features", "shoot", [0, 1])
  run = json.loads((tmp_path / "ppo" / "results.json").read_text())
  for test in ("main", "easy"):  # The intervals of mjsoccer.train's tables, over both seeds.
    assert row[test]["shoot_rate"] == results_json.method_entry(run, test, "ppo_features")[
        "shoot_rate"]
  assert row["wall_s_per_seed"]["n"] == 2 and row["wall_s_per_seed"]["mean"] > 0
  assert (tmp_path / "out" / "experience_shoot.png").read_bytes()[:4] == b"\x89PNG"
  assert "| `ppo_features` | shoot | 2,000 | 2 |" in (tmp_path / "out" / "results.md").read_text()
  with pytest.raises(SystemExit):
    deep_comparison.main(["--deep", str(tmp_path / "train"), "--out", str(tmp_path / "x")])
  assert "no finished deep-RL run in" in capsys.readouterr().err
  with pytest.raises(SystemExit):  # The same seeds twice: one would hide the other.
    deep_comparison.main(["--deep", f"{tmp_path / 'ppo'},{tmp_path / 'ppo'}", "--out",
                          str(tmp_path / "x")])
  assert "seed 0 of ppo_features (shoot, 2k) is in two runs" in capsys.readouterr().err
  assert not (tmp_path / "x").exists()


def test_the_budget_table_puts_budgets_side_by_side_and_names_what_is_missing():
  from mjsoccer.studies import deep_comparison

  def row(agent, steps, seeds, random, easy):
    def rate(mean):
      return {"shoot_rate": {"mean": mean, "ci95": [mean - 1, mean + 1]}}
    return dict(agent=agent, task="shoot", steps=steps, seeds=list(range(seeds)),
                main=rate(random), easy=rate(easy))

  lines = deep_comparison.budget_table([row("ppo_features", 300_000, 3, 4.0, 80.0),
                                        row("ppo_features", 1_500_000, 2, 7.0, 84.0),
                                        row("dqn_state", 300_000, 3, 2.0, 36.0)], "shoot")
  assert lines[0] == ("| agent | 300k: random starts | 300k: easy missions | 1.5M: random starts "
                      "| 1.5M: easy missions |")
  assert lines[2] == "| `dqn_state` | 2.0 [1.0, 3.0] | 36.0 [35.0, 37.0] | not run | not run |"
  assert lines[3] == ("| `ppo_features` | 4.0 [3.0, 5.0] | 80.0 [79.0, 81.0] "
                      "| 7.0 [6.0, 8.0] (2 seeds) | 84.0 [83.0, 85.0] (2 seeds) |")
  assert deep_comparison.budget_table([], "shoot_avoid") == []


def test_a_sampling_test_draws_each_trials_actions_from_its_own_generator():
  """As its policy samples, an agent's test trials do not depend on how many
  simulations run them, and a second test repeats the first."""
  from mjsoccer.adapters.gym_vector import make_inner_env
  from mjsoccer.adapters.sb3_vec import SoccerSB3VecEnv
  args = DeepArgs(observation="privileged", test_sampling=True, time_limit_steps=90,
                  action_repeat=3, **{k: v for k, v in TINY.items() if k not in (
                      "time_limit_steps",)})
  model = agents.make_model(args, SoccerSB3VecEnv("shoot", 2, observation="privileged"), seed=0)
  outcomes = []
  for num_envs in (2, 3, 3):
    config = evaluate.test_config(args, num_envs)
    env = make_inner_env(config, seed=[1, 0])
    outcomes.append(evaluate.play(args, model, config, env, trials=6, placement_seed=4,
                                  distance=0.2))
    env.close()
  assert outcomes[0] == outcomes[1] == outcomes[2]
  deterministic = dataclasses.replace(args, test_sampling=False)
  config = evaluate.test_config(deterministic, 3)
  env = make_inner_env(config, seed=[1, 0])
  assert evaluate.play(deterministic, model, config, env, trials=6, placement_seed=4,
                       distance=0.2) != outcomes[0]


def test_a_run_folder_from_before_a_field_existed_resumes_with_its_default(tmp_path):
  args = DeepArgs(observation="privileged", shaping="behind_ball", action_repeat=4)
  older = {k: v for k, v in args.to_json().items() if k not in ("table_actor", "test_sampling")}
  (tmp_path / "args.json").write_text(json.dumps(older))
  deeprl_main.check_arguments(tmp_path, args)  # Resumes: the fields it lacks had their defaults.
  other = dataclasses.replace(args, observation="onehot", table_actor=True)
  with pytest.raises(ValueError, match="table_actor: False -> True"):
    deeprl_main.check_arguments(tmp_path, other)
