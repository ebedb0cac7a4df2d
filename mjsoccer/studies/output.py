"""Where a study writes: ``docs/results/<study>/`` (relative to the folder it
runs in, the repository root), or ``--out``; one results.json, atomically.

The studies that learn tables or keep checkpoints (ceiling, table_search,
ablation, memory_designs, dyna_qg) keep them in a working folder ``--work``
(``runs/<study>``, resumable) and write their summary to ``--out``
(`report_dir`: ``docs/results/<study>/``)."""

from __future__ import annotations

import argparse
import io
import json
import pathlib
import sys

from mjsoccer import atomic
from mjsoccer import cli
from mjsoccer import files
from mjsoccer.stats import wilson_interval

RESULTS_ROOT = pathlib.Path("docs") / "results"


def parser(study: str, description: str) -> argparse.ArgumentParser:
  """A study's argument parser, with its ``--out``."""
  result = cli.Parser(prog=f"python -m mjsoccer.studies.{study}",
                      description=description,
                      formatter_class=argparse.RawDescriptionHelpFormatter)
  result.add_argument("--out", default=str(RESULTS_ROOT / study),
                      help="folder for results.json (default: %(default)s)")
  return result


def report_dir(study: str) -> str:
  """The default ``--report`` of a study with a working folder."""
  return str(RESULTS_ROOT / study)


REPORT_HELP = "folder for the summary results.json (the tables stay in --work)"


def rate(goals: int, trials: int) -> dict:
  """A shooting rate in % with its Wilson 95 % interval."""
  interval = wilson_interval(goals, trials)
  return dict(goals=goals, trials=trials, rate=round(100 * interval.rate, 1),
              ci95=[round(100 * interval.low, 1), round(100 * interval.high, 1)])


def write(out, results: dict, name: str = "results.json") -> pathlib.Path:
  """``out/<name>``; also printed, for a reader at the terminal."""
  path = files.write_json_atomic(pathlib.Path(out) / name, results)
  json.dump(results, sys.stdout, indent=1)
  print(f"\nwritten: {path}")
  return path


def write_png(path, figure) -> pathlib.Path:
  """A matplotlib ``figure`` laid out and written as PNG to ``path``, atomically."""
  figure.tight_layout()
  buffer = io.BytesIO()
  figure.savefig(buffer, format="png")
  path = pathlib.Path(path)
  atomic.write_bytes(path, buffer.getvalue())
  return path
