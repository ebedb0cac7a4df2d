"""wall_time.json lists every invocation of a resumed run, and their total."""

import json
import time

import pytest

from mjsoccer import wall_time


class FakeClock:
  def __init__(self):
    self.now = 0.0

  def __call__(self):
    return self.now


def _saved(out):
  return json.loads((out / "wall_time.json").read_text())


def test_an_interrupted_then_resumed_run_lists_both_invocations_and_their_total(tmp_path):
  clock = FakeClock()
  with pytest.raises(KeyboardInterrupt):
    with wall_time.InvocationClock(tmp_path, clock=clock):
      clock.now += 100.0
      raise KeyboardInterrupt
  with wall_time.InvocationClock(tmp_path, clock=clock) as second:
    clock.now += 50.0
    assert second.total_s == 150.0 and second.invocations == 2
  saved = _saved(tmp_path)
  assert [(i["seconds"], i["outcome"]) for i in saved["invocations"]] == [
      (100.0, "interrupted"), (50.0, "finished")]
  assert saved["total_s"] == 150.0
  assert wall_time.text(saved) == "2.5 min over 2 invocations (the run was resumed)"


def test_a_killed_invocation_keeps_its_last_update(tmp_path):
  clock = wall_time.InvocationClock(tmp_path, interval_s=0.01)
  clock.__enter__()  # Never left, as under kill -9.
  time.sleep(0.2)
  saved = _saved(tmp_path)
  assert saved["invocations"][-1]["outcome"] == "running"
  assert saved["invocations"][-1]["seconds"] > 0
  clock._stop.set()  # The killed process's updates end with it.
  with wall_time.InvocationClock(tmp_path, clock=FakeClock()):
    pass
  first, second = _saved(tmp_path)["invocations"]
  assert first["outcome"] == wall_time.KILLED and first["seconds"] > 0
  assert second["outcome"] == "finished"


def test_the_older_layout_becomes_one_listed_entry(tmp_path):
  (tmp_path / "wall_time.json").write_text(json.dumps(dict(seconds=60.0, invocations=2)))
  with wall_time.InvocationClock(tmp_path, clock=FakeClock()):
    pass
  saved = _saved(tmp_path)
  assert len(saved["invocations"]) == 2 and saved["total_s"] == 60.0
