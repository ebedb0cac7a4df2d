"""The commands README.md and docs/usage.md show, run as a new user runs them.

Every shell command the two pages show (```bash blocks, indented blocks and
inline code that starts with a program) is listed here once, in
`HOW_EACH_IS_CHECKED`: the cheap ones run for real, as written, in order,
in one fresh folder (`test_the_cheap_documented_commands_run_as_written`);
each of the others says why it is not run here and where it was measured. A
command added to or changed in the docs fails the inventory test until it is
listed.
"""

import os
import pathlib
import re
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCS = ("README.md", "docs/usage.md")
PROGRAMS = ("python -m mjsoccer", "pip install", "pytest", "mkdir")

RUN = "run here, as written"
"""Run by the slow test below, in the order listed, in one fresh folder."""
HOW_EACH_IS_CHECKED = {
    "python -m mjsoccer.train --preset quick": RUN,
    "python -m mjsoccer.replay runs/<name>/episodes/only_qg_main_goal_trial23.rrd":
        RUN + ", on a recording of the quick run (that file is the default run's)",
    "python -m mjsoccer.replay FILE.rrd": "the same command as the README's replay line",
    "python -m mjsoccer.replay --web runs/<name>/episodes/only_qg_main_goal_trial23.rrd":
        RUN + ", on the quick run's recording: it serves until SIGTERM ends it and Rerun",
    "python -m mjsoccer.realrobot.run --camera 0 --port /dev/ttyUSB0 "
    "--policy runs/<name>/qtables/qg_seed0.npz":
        RUN + ": without a camera it refuses in one line, rc 2",
    "python -m mjsoccer.hil.emulator --trials 3":
        RUN + ", driven by the realrobot.run command it prints",
    "python -m mjsoccer.sweep --preset tiny --out sweeps/smoke": RUN,
    "mkdir -p sweeps && cp -r docs/results/compare sweeps/compare && "
    "python -m mjsoccer.sweep --preset compare --out sweeps/compare": RUN,
    # Too long for the suite; each is parsed by test_documented_commands.py, and
    # was started as written in a fresh clone where a time is given.
    "pip install -e . && python -m mjsoccer.train":
        "the default run, 22.9 min in a fresh clone (docs/results/table1_default_run.md)",
    'pip install -e ".[test,ray,deep]" && ruff check && pytest -n auto --dist loadfile':
        "the suite itself: .ci/run runs exactly this",
    'pytest -m "not slow"': "the suite's fast part",
    'pip install -e ".[ray]"': "part of the README's test install",
    'pip install -e ".[deep]"': "part of the README's test install",
    "python -m mjsoccer.sweep --method only_qg,sum,top_q,min_worst --enemies paper,goalkeeper "
    '--seeds 5 --grid "qg_alpha=0.05,0.1;coord_steps=100000" --out sweeps/alpha':
        "20 runs (2 enemies x 2 step sizes x 5 seeds) of 12-14 min on a core; started, "
        "interrupted and resumed",
    "python -m mjsoccer.sweep ... --executor ray [--address ADDR]":
        "a pattern, not a command: the Ray executor runs in tests/test_sweep.py",
    "python -m mjsoccer.deeprl --algo ppo --observation features --task shoot --steps 300000":
        "3 seeds of 300k PPO steps, about 2.5 min each; interrupted and resumed",
    "python -m mjsoccer.bench --sweep": "12 timed training runs: 3.2 min, busy",
    "python -m mjsoccer.sweep --preset deep":
        "the deep comparison, 72 runs, hours; started as written in a fresh clone, "
        "interrupted, and resumed by the same command",
    "python -m mjsoccer.train --states paper,clock_near,clock_near+teacher":
        "the default run with taught rows, about 100 min by the estimate in "
        "docs/results/privileged_teacher.md, which measures its taught design alone on 5 "
        "seeds; started as written in a fresh clone, interrupted, and resumed by the same "
        "command (it says so); tests/test_taught.py runs it at tiny budgets",
    "python -m mjsoccer.realrobot.run --run RUN --method only_qg@clock_near+teacher ...":
        "a pattern: tests/test_taught.py drives the emulator with such a table",
    "python -m mjsoccer.bench --compare-models f15b6c3":
        "interleaved timing rounds against a commit's model: 11.4 min, busy",
}


def shell_commands(doc: str) -> list[str]:
  """The shell commands ``doc`` shows, whitespace normalised, comments dropped."""
  text = (ROOT / doc).read_text()
  found = []
  for block in re.findall(r"```bash\n(.*?)```", text, re.S):
    for line in block.replace("\\\n", " ").splitlines():
      line = " ".join(line.split(" #")[0].split())
      if line:
        found.append(line)
  prose = re.sub(r"```.*?```", "", text, flags=re.S)
  for block in re.findall(r"(?:^|\n\n)((?: {4}.*\n)+)", prose):  # Indented code.
    found += [" ".join(line.split()) for line in block.splitlines()
              if line.strip().startswith(PROGRAMS)]
  for span in re.findall(r"`([^`]+)`", prose):  # Inline; a bare command name is a name.
    span = " ".join(span.split())
    if span.startswith(PROGRAMS) and len(shlex.split(span)) > (3 if span.startswith("python") else 2):
      found.append(span)
  return found


def test_every_documented_command_is_listed_with_how_it_is_checked():
  shown = {command for doc in DOCS for command in shell_commands(doc)}
  assert shown - set(HOW_EACH_IS_CHECKED) == set(), "a documented command nobody checks"
  assert set(HOW_EACH_IS_CHECKED) - shown == set(), "a listed command the docs no longer show"


def _run(folder, command: str, timeout: float = 600) -> subprocess.CompletedProcess:
  return subprocess.run(["bash", "-c", command], cwd=folder, capture_output=True, text=True,
                        timeout=timeout, env=dict(os.environ, MUJOCO_GL="egl"))


def _port_open(port: int) -> bool:
  with socket.socket() as probe:
    return probe.connect_ex(("127.0.0.1", port)) == 0


@pytest.mark.slow
def test_the_cheap_documented_commands_run_as_written(tmp_path):
  """A new user's folder: the quick run, its replay (plain and served), the
  robot command without a robot, the emulator driven by the command it prints,
  the tiny sweep and the comparison recipe."""
  commands = [c for c, how in HOW_EACH_IS_CHECKED.items() if how.startswith(RUN)]
  (tmp_path / "docs" / "results").mkdir(parents=True)
  shutil.copytree(ROOT / "docs" / "results" / "compare", tmp_path / "docs" / "results" / "compare")
  quick, replay, web, robot, emulator, tiny, recipe = commands

  done = _run(tmp_path, quick)
  assert done.returncode == 0, done.stderr[-2000:]
  (run,) = (tmp_path / "runs").iterdir()
  assert (run / "results.md").exists() and "smoke run" in (run / "results.md").read_text()
  recording = sorted((run / "episodes").glob("only_qg_*.rrd"))[0].relative_to(tmp_path)
  name = run.name

  def filled(command):
    return (command.replace("runs/<name>/episodes/only_qg_main_goal_trial23.rrd", str(recording))
            .replace("<name>", name))

  done = _run(tmp_path, filled(replay))
  assert done.returncode == 0, done.stderr[-2000:]
  assert "--web" in done.stdout + done.stderr  # No display here: it says how to watch it.

  served = subprocess.Popen(shlex.split(filled(web)), cwd=tmp_path, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
  try:
    deadline = time.monotonic() + 60
    while not _port_open(9090) and time.monotonic() < deadline and served.poll() is None:
      time.sleep(0.5)
    assert _port_open(9090), served.stdout.read() if served.poll() is not None else "no viewer"
  finally:
    served.send_signal(signal.SIGTERM)
    served.wait(30)
  deadline = time.monotonic() + 10
  while _port_open(9090) and time.monotonic() < deadline:
    time.sleep(0.2)
  assert not _port_open(9090), "SIGTERM left Rerun's web viewer serving"

  if not pathlib.Path("/dev/video0").exists():
    done = _run(tmp_path, filled(robot))
    assert done.returncode == 2, done.stderr[-2000:]
    said = done.stderr.strip().splitlines()
    assert len(said) == 1 and "camera" in said[0], done.stderr

  emulated = subprocess.Popen([sys.executable, "-m", *shlex.split(emulator)[2:]], cwd=tmp_path,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              env=dict(os.environ, MUJOCO_GL="egl"))
  try:
    printed = None
    for line in emulated.stdout:
      if line.startswith("drive it with: "):
        printed = line.removeprefix("drive it with: ").split("  (")[0].strip()
        break
    assert printed is not None and f"--run runs/{name}" in printed, printed
    done = _run(tmp_path, printed)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert emulated.wait(60) == 0
  finally:
    emulated.kill()
    emulated.wait(10)

  done = _run(tmp_path, tiny)
  assert done.returncode == 0, done.stderr[-2000:]
  assert (tmp_path / "sweeps" / "smoke" / "results.md").exists()

  done = _run(tmp_path, recipe)
  assert done.returncode == 0, done.stderr[-2000:]
  assert "0 to run" in done.stderr
