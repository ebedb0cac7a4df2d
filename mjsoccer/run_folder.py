"""The layout of a run folder, in one place: every path that training, the
pipeline, the sweep and the real robot read or write under ``--out``.

::

  <out>/results.json, results.md, wall_time.json
  <out>/qtables/<table>_seed<k>.npz
  <out>/phases/<job>/seed<k>/done.json, curve.json, ...
  <out>/phases/eval[_<test>]/<method>/seed<k>.json
  <out>/phases/gap_<source>/<method>/seed<k>.json
  <out>/phases/reference/<test>/<policy>.json
  <out>/phases/reference/tables/state@<design>.npz

A design taught by a privileged teacher (``--states clock_near+teacher``)
keeps its teacher's and student's deep-RL run folders inside the run::

  <out>/taught/teacher/, <out>/taught/student/  (each laid out as below)

A deep-RL run (`python -m mjsoccer.deeprl`) keeps the same top files and::

  <out>/phases/deeprl/seed<k>/model.zip, progress.json, generators.pkl, done.json
  <out>/phases/deeprl_test/<test>/seed<k>.json
"""

from __future__ import annotations

import pathlib

RESULTS_JSON = "results.json"
WALL_TIME_JSON = "wall_time.json"


def results_path(out) -> pathlib.Path:
  return pathlib.Path(out) / RESULTS_JSON


def wall_time_path(out) -> pathlib.Path:
  return pathlib.Path(out) / WALL_TIME_JSON


def qtables_dir(out) -> pathlib.Path:
  return pathlib.Path(out) / "qtables"


def qtable_path(out, name: str, seed: int) -> pathlib.Path:
  """Table ``name`` (``qg``, ``learn@clock_near``, ...) of training seed ``seed``."""
  return qtables_dir(out) / f"{name}_seed{seed}.npz"


def phase_dir(out, job: str, seed: int) -> pathlib.Path:
  """Learning job ``job``'s folder for ``seed``: its checkpoint, curve and done mark."""
  return pathlib.Path(out) / "phases" / job / f"seed{seed}"


def done_path(out, job: str, seed: int) -> pathlib.Path:
  """Written when job ``job`` of ``seed`` is learned: its steps, trials, wall seconds."""
  return phase_dir(out, job, seed) / "done.json"


def curve_path(out, job: str, seed: int) -> pathlib.Path:
  return phase_dir(out, job, seed) / "curve.json"


def eval_path(out, method: str, seed: int, test: str = "main",
              source: str | None = None) -> pathlib.Path:
  """A method's test trials: ``eval[_easy]/<method>/seed<k>.json``; with a
  ``source``, the transfer-gap copy ``gap_<source>/...``."""
  folder = "eval" if test == "main" else f"eval_{test}"
  if source is not None:
    folder = f"gap_{source}"
  return pathlib.Path(out) / "phases" / folder / method / f"seed{seed}.json"


def reference_path(out, policy: str, test: str) -> pathlib.Path:
  """A reference policy's test trials."""
  return pathlib.Path(out) / "phases" / "reference" / test / f"{policy}.json"


def reference_table_path(out, policy: str) -> pathlib.Path:
  """The table of a reference policy fitted in the run (``state@<design>``: the
  orbit read through a memory design), a Q-table file the real robot loads."""
  return pathlib.Path(out) / "phases" / "reference" / "tables" / f"{policy}.npz"


def deeprl_seed_dir(out, seed: int) -> pathlib.Path:
  """A deep-RL agent's training folder for ``seed``: its checkpoint and done mark."""
  return pathlib.Path(out) / "phases" / "deeprl" / f"seed{seed}"


def deeprl_test_path(out, test: str, seed: int) -> pathlib.Path:
  """A deep-RL agent's test trials."""
  return pathlib.Path(out) / "phases" / "deeprl_test" / test / f"seed{seed}.json"


def taught_run_dir(out, agent: str) -> pathlib.Path:
  """The deep-RL run folder of a taught design's ``agent`` ("teacher" or
  "student") inside training run ``out``."""
  return pathlib.Path(out) / "taught" / agent
