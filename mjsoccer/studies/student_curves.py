"""Camera-only students' greedy shoot rate against their training, beside their teacher's.

  python -m mjsoccer.studies.student_curves --students RUN[,RUN...] --teachers RUN[,RUN...] \\
      --reference "hand-written orbit=53" --out docs/results/privileged_teacher/student_curves.png

Each student (a `mjsoccer.deeprl` run) is a line per seed: its greedy
curve (``greedy_shoot_rate``: random starts, held-out trials, acting as its
tests act) against its control steps of experience, DAgger's included; with
``--with-teacher-steps`` each line starts after its teacher's steps. The
teachers' own curves are drawn dashed, and the mean of their test rates
(Table 1's common trials, each run's results.json) and each ``--reference
NAME=RATE`` as horizontal lines.
"""

from __future__ import annotations

import argparse
import pathlib

from matplotlib.figure import Figure

from mjsoccer import cli
from mjsoccer import files
from mjsoccer.deeprl import learn
from mjsoccer.deeprl.config import read_run_args
from mjsoccer.studies import output

PROG = "python -m mjsoccer.studies.student_curves"
CURVE_KEY = "greedy_shoot_rate"


def curves(run: str) -> dict[int, list[tuple[int, float]]]:
  """Seed -> (control steps, greedy rate) of deep-RL run ``run``'s curve."""
  args = read_run_args(run)
  found = {}
  for seed in args.seeds:
    path = learn.seed_dir(run, seed) / "progress.json"
    points = ([(p["control_steps"], p[CURVE_KEY]) for p in files.read_json(path)["curve"]
               if p.get(CURVE_KEY) is not None] if path.exists() else [])
    if points:
      found[seed] = points
  if not found:
    raise ValueError(f"{run!r} has no greedy curve yet (no seed's progress.json with "
                     f"{CURVE_KEY}); train it with --greedy-trials above 0")
  return found


def test_rate(run: str) -> float | None:
  """The shoot rate of ``run``'s test from random starts (its results.json), if done."""
  path = pathlib.Path(run) / "results.json"
  if not path.exists():
    return None
  methods = files.read_json(path)["methods"]
  return next(iter(methods.values()))["shoot_rate"]["mean"]


def parse_reference(text: str) -> tuple[str, float]:
  name, _, rate = text.rpartition("=")
  try:
    return name.strip(), float(rate)
  except ValueError:
    raise argparse.ArgumentTypeError(f"{text!r} is not NAME=RATE, e.g. orbit=53") from None


def plot(path, students: list[str], teachers: list[str], references, labels: list[str],
         with_teacher_steps: bool = False) -> pathlib.Path:
  """The figure (module doc), written atomically as PNG to ``path``."""
  figure = Figure(figsize=(7.0, 4.5), dpi=120)
  axis = figure.subplots()
  offset = 0
  rates = []
  for teacher in teachers:
    teacher_curves = curves(teacher)
    for seed, points in teacher_curves.items():
      axis.plot([s / 1e6 for s, _ in points], [r for _, r in points], "--", color="0.6",
                label=f"teacher (true poses), seed {seed}")
      if with_teacher_steps:
        offset = max(offset, points[-1][0])
    rate = test_rate(teacher)
    if rate is not None:
      rates.append(rate)
  if rates:
    mean = sum(rates) / len(rates)
    axis.axhline(mean, color="0.3", linewidth=1.0,
                 label=f"teachers' test: {mean:.0f} %" + (f" (mean of {len(rates)})"
                                                           if len(rates) > 1 else ""))
  for run, label in zip(students, labels):
    for seed, points in curves(run).items():
      axis.plot([(offset + s) / 1e6 for s, _ in points], [r for _, r in points], "-o",
                markersize=3, label=f"{label}, seed {seed}")
  for index, (name, rate) in enumerate(references):
    axis.axhline(rate, color=f"C{6 + index}", linestyle=":", label=f"{name}: {rate:g} %")
  axis.set_xlabel("control steps of experience (millions)"
                  + (", the teacher's first" if with_teacher_steps and teacher else ""))
  axis.set_ylabel("greedy shoot rate from random starts (%)")
  axis.set_ylim(0, 100)
  axis.grid(alpha=0.3)
  axis.legend(fontsize=7, loc="upper left")
  return output.write_png(path, figure)


def main(argv=None) -> int:
  parser = cli.Parser(prog=PROG, description=__doc__.split("\n\n")[0])
  parser.add_argument("--students", type=cli.text_list, required=True,
                      help="comma list of student run folders")
  parser.add_argument("--labels", default="", help="comma list of their labels (default: "
                                                   "the folders' names)")
  parser.add_argument("--teachers", type=cli.text_list, default=(),
                      help="comma list of their teachers' run folders")
  parser.add_argument("--reference", type=parse_reference, action="append", default=[],
                      help="a horizontal line NAME=RATE (%%), e.g. \"hand-written orbit=53\"; "
                           "may repeat")
  parser.add_argument("--with-teacher-steps", action="store_true",
                      help="start each student's line after its teacher's steps")
  parser.add_argument("--out", required=True, help="the PNG to write")
  options = parser.parse_args(argv)
  students = list(options.students)
  labels = [s for s in options.labels.split(",") if s] or [pathlib.Path(s).name for s in students]
  if len(labels) != len(students):
    parser.error(f"--labels has {len(labels)} names for {len(students)} students")
  try:
    path = plot(options.out, students, list(options.teachers), options.reference, labels,
                options.with_teacher_steps)
  except ValueError as error:
    parser.error(str(error))
  print(f"written: {path}")
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
