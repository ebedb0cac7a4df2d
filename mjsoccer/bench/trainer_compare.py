"""The batched trainer of this checkout against another commit's, interleaved.

``python -m mjsoccer.bench --compare-trainer f15b6c3`` unpacks the commit's
tree (``git archive``) into a temporary folder and times its training loop
and this checkout's alternately, round by round (the order swapping each
round), each round a fresh process that imports its own code and learns one
table (`speed.trainer`, or ``mjsoccer.bench._time_trainer`` in the commits
from before the bench was a package) for ``--batched-steps`` control steps
after the same warm-up. A machine whose speed drifts weighs on both alike;
the report gives each round's control steps/s and the median of the rounds'
ratios (this checkout's over the reference's).
"""

from __future__ import annotations

import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile

from mjsoccer.bench import rounds as rounds_lib

_TIMER = """
import json, sys, time
task, steps, num_envs, threads, seed = json.loads(sys.argv[1])
try:
  from mjsoccer.bench import speed
except ImportError:  # A commit whose bench was one module.
  from mjsoccer import bench
  rate = 1.0 / bench._time_trainer(task, steps, num_envs, threads, 80, 60, seed)
else:
  runner, _ = speed.trainer(task, num_envs, threads, seed)
  warmed = speed.warm_up(runner)
  start = time.perf_counter()
  runner.run(budget=warmed + steps)
  rate = (runner.total_steps - warmed) / (time.perf_counter() - start)
print(json.dumps({"steps_per_s": rate}))
"""


def this_checkout() -> pathlib.Path:
  """The folder holding the imported ``mjsoccer`` package."""
  import mjsoccer
  return pathlib.Path(mjsoccer.__file__).resolve().parent.parent


def unpack_commit(reference: str, stack) -> pathlib.Path:
  """``reference``'s tree in a temporary folder of ``stack``; ValueError with
  the fix when git cannot give it."""
  checkout = this_checkout()
  target = pathlib.Path(stack.enter_context(tempfile.TemporaryDirectory()))
  archive = subprocess.run(["git", "-C", str(checkout), "archive", "--format=tar", reference],
                           capture_output=True)
  if archive.returncode:
    raise ValueError(f"--compare-trainer {reference}: not a commit git can archive in "
                     f"{checkout} ({archive.stderr.decode().strip() or 'git failed'}); give "
                     "a commit of this checkout")
  subprocess.run(["tar", "-x", "-C", str(target)], input=archive.stdout, check=True)
  if not (target / "mjsoccer").is_dir():
    raise ValueError(f"--compare-trainer {reference}: that commit has no mjsoccer package")
  return target


def time_trainer(code: pathlib.Path, task: str, steps: int, num_envs: int, threads: int,
                 seed: int) -> float:
  """Control steps/s of the trainer of the code in folder ``code``, in a fresh process."""
  env = dict(os.environ, PYTHONPATH=str(code))
  done = subprocess.run([sys.executable, "-c", _TIMER,
                         json.dumps([task, steps, num_envs, threads, seed])],
                        cwd=code, env=env, capture_output=True, text=True)
  if done.returncode:
    raise RuntimeError(f"the trainer of {code} failed:\n{done.stderr[-2000:]}")
  return float(json.loads(done.stdout.strip().splitlines()[-1])["steps_per_s"])


def compare_trainers(reference: pathlib.Path, task: str = "shoot_avoid", steps: int = 20_000,
                     rounds: int = 5, num_envs: int = 128, threads: int = 2,
                     seed: int = 0) -> dict:
  """Alternating rounds of this checkout's trainer and ``reference``'s."""
  def timer(code):
    return lambda _: time_trainer(code, task, steps, num_envs, threads, seed)
  timed = rounds_lib.alternate(rounds, {"ours": timer(this_checkout()),
                                        "theirs": timer(reference)})
  ours, theirs = timed["ours"], timed["theirs"]
  ratios = [a / b for a, b in zip(ours, theirs)]
  return {
      "task": task, "num_envs": num_envs, "threads": threads, "steps_per_round": steps,
      "trainer_steps_per_s": [round(r, 1) for r in ours],
      "reference_trainer_steps_per_s": [round(r, 1) for r in theirs],
      "ratio_per_round": [round(r, 3) for r in ratios],
      "ratio": round(statistics.median(ratios), 3),
  }
