"""A table's trials saved at its decisions and played on with other actions:
the branch of the table's own action is the saved trial itself, and a
branch's first action lasts until the state changes. The tables on the way
from one table to another: each path runs from one table's own play to the
other's, on the same trials."""

import numpy as np
import pytest

from mjsoccer import files
from mjsoccer.baselines import state_policy
from mjsoccer.baselines.memory_proxy import proxy_table
from mjsoccer.learners import qtable_io
from mjsoccer.perception import memory
from mjsoccer.rollout import branches
from mjsoccer.studies import branched_table
from mjsoccer.studies import table_path
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.tasks.memory_env import with_memory

LIMIT = 160


@pytest.fixture(scope="module")
def played():
  design = memory.get_design("clock_near")
  table = proxy_table(design, np.zeros((memory.space_size("g@clock_near"), 9)))
  env = with_memory(BatchedVectorEnv("shoot", 12, seed=0), design)
  seeds = [[3, i] for i in range(12)]
  return env, table, branches.play_table(env, table, seeds, time_limit_steps=LIMIT, save=True)


def test_the_table_plays_its_trials_as_a_greedy_test_does(played):
  env, table, play = played
  assert play.saves is not None and len(play.saves) == play.decisions.sum()
  assert (play.saves.step < LIMIT).all()
  # A decision is a change of state: consecutive saves of a trial differ in state.
  for trial in range(12):
    mine = play.saves.state[play.saves.trial == trial]
    assert mine.size >= 1 and (mine[1:] != mine[:-1]).all()


def test_the_branch_of_the_tables_own_action_is_the_saved_trial(played):
  env, table, play = played
  saves = play.saves.take(np.arange(0, len(play.saves), 3))
  found = branches.branch_goal_steps(env, table, saves, table[saves.state], horizon=LIMIT,
                                     time_limit_steps=LIMIT)
  goal = play.goal_step[saves.trial]
  assert (found == np.where(goal >= 0, goal - saves.step, -1)).all()


class _Recorded:
  """An env that records the actions it is stepped with, beside the states they met."""

  def __init__(self, env):
    self.env, self.steps = env, []

  def __getattr__(self, name):
    return getattr(self.env, name)

  def step(self, actions, running):
    self.steps.append((self.env.observe()["g"], np.asarray(actions).copy(), running.copy()))
    return self.env.step(actions, running)


def test_a_branch_holds_its_action_until_the_state_changes_then_the_table_acts(played):
  env, table, play = played
  saves = play.saves.take(np.arange(min(env.num_envs, len(play.saves))))
  other = (table[saves.state] + 4) % 9
  recorded = _Recorded(env)
  branches.branch_goal_steps(recorded, table, saves, other, horizon=60, time_limit_steps=LIMIT)
  states = np.array([s for s, _, _ in recorded.steps])
  actions = np.array([a for _, a, _ in recorded.steps])
  running = np.array([r for _, _, r in recorded.steps])
  for row in range(len(saves)):
    left = np.flatnonzero(states[:, row] != saves.state[row])
    changed = left[0] if left.size else states.shape[0]
    assert changed >= 1
    assert (actions[:changed, row] == other[row]).all()
    later = running[changed:, row]
    assert (actions[changed:, row][later] == table[states[changed:, row][later]]).all()
  with pytest.raises(ValueError, match="one action per save"):
    branches.branch_goal_steps(env, table, saves, other[:-1], horizon=5, time_limit_steps=LIMIT)
  with pytest.raises(ValueError, match="argmax"):
    branches.branch_goal_steps(env, np.zeros((3, 9)), saves, other, horizon=5,
                               time_limit_steps=LIMIT)


def test_a_change_is_proposed_only_where_its_paired_advantage_holds():
  table = np.zeros(4, np.int64)
  found = {
      0: (np.array([0.0, 0.3, 0.1]), np.array([0.0, 0.1, 0.1]), 8),  # t 3: changed.
      1: (np.array([0.0, 0.3, 0.0]), np.array([0.0, 0.3, 0.1]), 8),  # t 1: kept.
      2: (np.array([0.0, -0.1, -0.2]), np.array([0.0, 0.1, 0.1]), 8),  # Nothing better.
  }
  decisions = np.array([10, 100, 100, 0])
  proposed = branched_table.propose(table, found, decisions, trials=10, changes=5, min_t=1.5)
  assert [(p["state"], p["action"], p["was"]) for p in proposed] == [(0, 1, 0)]
  assert proposed[0]["gain"] == pytest.approx(0.3)


def test_the_study_starts_only_from_a_q_g_file(tmp_path, capsys):
  q = tmp_path / "qr.npz"
  qtable_io.save_qtable(q, np.zeros((11, 9)), space="r", seed=0, hyperparameters={})
  with pytest.raises(SystemExit) as stop:
    branched_table.main(["--start", str(q), "--seed", "0", "--work", str(tmp_path / "w")])
  assert stop.value.code == 2
  assert "start from a Q^g file" in capsys.readouterr().err
  with pytest.raises(SystemExit):
    branched_table.main(["--start", str(q), "--seed", "0", "--work", str(tmp_path)])
  assert "exists" in capsys.readouterr().err
  with pytest.raises(SystemExit):
    branched_table.main(["--start", str(q), "--seed", "0", "--search-distance", "-1",
                         "--work", str(tmp_path / "w")])
  assert "--search-distance -1.0" in capsys.readouterr().err
  assert not (tmp_path / "w").exists()
  path = tmp_path / "qg.npz"  # The paper's own table loads as a start.
  qtable_io.save_qtable(path, np.eye(9)[state_policy.memoryless_table()], space="g", seed=0,
                        hyperparameters={})
  table, design = branched_table.start_table(path)
  assert design == "paper" and (table == state_policy.memoryless_table()).all()


def test_a_candidate_is_kept_only_if_fresh_saves_confirm_it():
  n = 20
  state = np.repeat([0, 1], n)
  saves = branches.Saves(rows={"x": np.zeros((2 * n, 1))}, shared={}, state=state,
                         trial=np.arange(2 * n), step=np.zeros(2 * n, np.int64))
  play = branches.TablePlay(goal_step=np.full(2 * n, -1), decisions=np.array([n, n]),
                            saves=saves)

  class Brancher:  # State 0's action scores within 10 steps; state 1's never.
    horizon = 300

    def __call__(self, table, chosen, actions):
      return np.where(chosen.state == 0, 10, -1)

  table = np.zeros(2, np.int64)
  candidates = [dict(state=0, action=3, was=0, advantage=0.5, t=3.0, saves=4, gain=0.1),
                dict(state=1, action=5, was=0, advantage=0.9, t=3.0, saves=4, gain=0.5)]
  screened = np.array([0, 1, 2, 3, n, n + 1, n + 2, n + 3])
  visiting = branched_table.trials_visiting(play, 2)
  kept = branched_table.confirm(Brancher(), table, play, candidates, visiting,
                                np.random.default_rng(0), saves_each=8, exclude=screened,
                                gamma=0.998, trials=2 * n, min_t=2.0)
  assert [c["state"] for c in kept] == [0]
  assert kept[0]["advantage"] == pytest.approx(0.998 ** 10)
  assert kept[0]["screened_advantage"] == 0.5 and kept[0]["saves"] == 8


def test_a_whole_branch_takes_its_action_at_every_visit_of_its_state(played):
  env, table, play = played
  saves = play.saves.take(np.arange(min(env.num_envs, len(play.saves))))
  other = (table[saves.state] + 4) % 9
  recorded = _Recorded(env)
  branches.branch_goal_steps(recorded, table, saves, other, horizon=60, time_limit_steps=LIMIT,
                             whole=True)
  states = np.array([s for s, _, _ in recorded.steps])
  actions = np.array([a for _, a, _ in recorded.steps])
  running = np.array([r for _, _, r in recorded.steps])
  at_start = (states == saves.state[None, :]) & running
  assert (actions[at_start] == np.broadcast_to(other, states.shape)[at_start]).all()
  elsewhere = ~(states == saves.state[None, :]) & running
  assert (actions[elsewhere] == table[states[elsewhere]]).all()


@pytest.mark.slow
def test_the_study_writes_each_iterations_table_for_the_robot_and_never_loses_goals(tmp_path):
  from mjsoccer.realrobot import policy as policy_lib
  design = memory.get_design("clock_near")
  start = tmp_path / "start.npz"
  table = proxy_table(design, np.zeros((memory.space_size("g@clock_near"), 9)))
  qtable_io.save_qtable(start, np.eye(9)[table], space="g@clock_near", seed=0,
                        hyperparameters={})
  work = tmp_path / "work"
  assert branched_table.main([
      "--start", str(start), "--seed", "0", "--iterations", "2", "--search-trials", "8",
      "--saves", "48", "--per-state", "4", "--horizon", "60", "--candidates", "6",
      "--confirm-saves", "4", "--min-t", "0", "--screen-t", "0", "--trials", "2",
      "--envs", "8", "--threads", "1", "--change", "whole", "--search-distance", "0.5",
      "--work", str(work)]) == 0
  result = files.read_json(work / "results.json")
  assert result["search_distance"] == 0.5 and result["iterations"][0]["search_goals"] > 0
  assert [i["iteration"] for i in result["iterations"]] == [0, 1, 2]
  for record in result["iterations"][:-1]:
    if "accepted_goals" in record:  # A kept change scores at least the goals it replaced.
      assert record["accepted_goals"] >= record["search_goals"]
  for index in range(3):
    loaded = policy_lib.load_policy(run_dir=work / f"iter{index}", method="only_qg@clock_near")
    assert loaded.design == "clock_near"
  assert result["branch_steps"] > 0


# The tables on the way from one table to another (`mjsoccer.studies.table_path`).
def test_the_path_counts_double_up_to_every_differing_state():
  assert table_path.path_counts(0) == [0]
  assert table_path.path_counts(5) == [0, 1, 2, 4, 5]
  assert table_path.path_counts(8) == [0, 1, 2, 4, 8]


def _save(path, table, space):
  qtable_io.save_qtable(path, np.eye(9)[table], space=space, seed=0, hyperparameters={})
  return str(path)


@pytest.mark.slow
def test_each_path_runs_from_one_tables_play_to_the_others(tmp_path):
  design = memory.get_design("clock_near")
  source = proxy_table(design, np.zeros((memory.space_size("g@clock_near"), 9)))
  env = with_memory(BatchedVectorEnv("shoot", 12, seed=[0, 5], nthread=1), design)
  seeds = [[table_path.PATH_SEED, 0, i] for i in range(12)]

  def play(table):  # As the study plays them with --distance 0.5 --time-limit-steps 300.
    return branches.play_table(env, table, seeds, time_limit_steps=300, mission_distance=0.5)

  # The destination differs where the source's own trials decide most.
  entered = play(source).decisions
  changed = np.sort(np.argsort(-entered, kind="stable")[:5])
  destination = source.copy()
  destination[changed] = (source[changed] + 4) % 9
  args = ["--from", _save(tmp_path / "a.npz", source, "g@clock_near"),
          "--to", _save(tmp_path / "b.npz", destination, "g@clock_near"),
          "--trials", "12", "--envs", "12", "--threads", "1", "--random-orders", "1",
          "--labels", "start,end", "--distance", "0.5",
          "--time-limit-steps", "300", "--out", str(tmp_path / "out")]
  assert table_path.main(args) == 0
  result = files.read_json(tmp_path / "out" / "results.json")
  assert result["states_differ"] == 5 and result["design"] == "clock_near"
  assert result["labels"] == ["start", "end"] and result["distance"] == 0.5
  alone = [play(t).goals for t in (source, destination)]
  assert [result["goals"]["source"], result["goals"]["destination"]] == alone
  assert alone[0] != alone[1]  # The tables differ where it matters, so the path means something.
  assert {(p["direction"], p["order"]) for p in result["paths"]} == {
      ("from_to", "entries"), ("from_to", "random0"), ("to_from", "entries"),
      ("to_from", "random0")}
  for path in result["paths"]:
    assert [s["changed"] for s in path["path"]] == [0, 1, 2, 4, 5]
    ends = alone if path["direction"] == "from_to" else alone[::-1]
    assert [path["path"][0]["goals"], path["path"][-1]["goals"]] == ends
    assert sorted(path["states"]) == changed.tolist()
    assert path["lowest"] == min(s["goals"] for s in path["path"])
  # A table on the way: the source with the first two states of the order taken.
  first = result["paths"][0]
  halfway = source.copy()
  halfway[first["states"][:2]] = destination[first["states"][:2]]
  assert first["path"][2] == dict(changed=2, goals=play(halfway).goals)
  assert (tmp_path / "out" / "paths.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_it_refuses_tables_of_two_designs(tmp_path, capsys):
  design = memory.get_design("clock_near")
  near = proxy_table(design, np.zeros((memory.space_size("g@clock_near"), 9)))
  paper = near[: memory.space_size("g")]
  with pytest.raises(SystemExit) as stop:
    table_path.main(["--from", _save(tmp_path / "a.npz", near, "g@clock_near"),
                     "--to", _save(tmp_path / "b.npz", paper, "g"), "--out", str(tmp_path / "o")])
  assert stop.value.code == 2
  assert "different designs" in capsys.readouterr().err
  with pytest.raises(SystemExit):
    table_path.main(["--from", str(tmp_path / "a.npz"), "--to", str(tmp_path / "a.npz"),
                     "--labels", "x,y,z", "--out", str(tmp_path / "o")])
  assert "--labels x,y,z: give two names" in capsys.readouterr().err
  with pytest.raises(SystemExit):
    table_path.main(["--from", str(tmp_path / "a.npz"), "--to", str(tmp_path / "a.npz"),
                     "--distance", "0", "--out", str(tmp_path / "o")])
  assert "--distance 0.0: give a distance in metres > 0" in capsys.readouterr().err
  assert not (tmp_path / "o").exists()
