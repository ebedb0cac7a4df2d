"""The tables on the way from one table to another: each path starts at one
table's own play and ends at the other's, on the same trials."""

import numpy as np
import pytest

from mjsoccer import files
from mjsoccer.baselines.memory_proxy import proxy_table
from mjsoccer.learners import qtable_io
from mjsoccer.perception import memory
from mjsoccer.rollout import branches
from mjsoccer.studies import table_path
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.tasks.memory_env import with_memory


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
