"""A sweep's configuration: methods x enemies x seeds x a grid of run arguments."""

from __future__ import annotations

import dataclasses
import typing

from mjsoccer import cli
from mjsoccer import files
from mjsoccer.checks import check_choice
from mjsoccer.learners import coordination
from mjsoccer.training import config as train_config

RESUMABLE_DIFFERENCES = frozenset({"out", "workers", "executor", "address"})
"""Arguments a sweep may be resumed with changed: they change no result."""

EXECUTORS = ("local", "ray")
KINDS = ("train", "deeprl")
"""What a sweep's runs are: `python -m mjsoccer.train` runs (`TrainArgs`) or
`python -m mjsoccer.deeprl` runs (`DeepArgs`)."""
_arg = cli.arg


def run_class(kind: str):
  """The configuration class of a sweep kind's runs."""
  check_choice("sweep kind", kind, KINDS)
  if kind == "deeprl":
    from mjsoccer.deeprl.config import DeepArgs
    return DeepArgs
  return train_config.TrainArgs


def parse_grid(text: str, kind: str = "train") -> dict[str, tuple]:
  """``"qg_alpha=0.05,0.1;coord_steps=100000"`` -> {field: values}: one
  argument of the runs' command (`python -m mjsoccer.train`, or for a
  ``deeprl`` sweep `python -m mjsoccer.deeprl`) per ``;``-separated entry; an
  entry with one value sets it for every run, one with several sweeps it."""
  hints = typing.get_type_hints(run_class(kind))
  grid: dict[str, tuple] = {}
  for entry in (e.strip() for e in text.split(";")):
    if not entry:
      continue
    name, sep, values = entry.partition("=")
    name = name.strip().replace("-", "_")
    if name not in hints:
      command = "python -m mjsoccer." + ("deeprl" if kind == "deeprl" else "train")
      raise ValueError(f"{name!r} is not an argument of {command} (see its --help)")
    is_list = typing.get_origin(hints[name]) is tuple  # one value: the whole comma list
    if not sep or not (values.strip() or is_list):
      raise ValueError(f"grid entry {entry!r} is not FIELD=VALUE[,VALUE...]; for example "
                       "'qg_alpha=0.05,0.1;coord_steps=100000'")
    if name in SweepArgs.FIXED_BY_SWEEP:
      raise ValueError(f"grid entry {name!r} is set by the sweep itself; use --"
                       f"{SweepArgs.FIXED_BY_SWEEP[name]} instead")
    if name in grid:
      raise ValueError(f"grid names {name!r} twice; give its values in one entry")
    parts = [values] if is_list else values.split(",")
    grid[name] = tuple(train_config.parse_value(hints[name], p.strip(), name) for p in parts)
  return grid


@dataclasses.dataclass(frozen=True)
class SweepArgs:
  """Everything a sweep depends on; each of its runs is a `TrainArgs`."""
  preset: str = _arg("default", "starting values: 'default', 'compare' (every method "
                                "against the paper's enemy, the goalkeeper and the learned "
                                "enemy, 5 seeds) or 'tiny' (a smoke sweep)")
  out: str | None = _arg(None, "sweep folder; default sweeps/<name>. Rerun with the same "
                               "folder to resume: finished runs are never redone")
  methods: tuple[str, ...] = _arg(coordination.PAPER_METHODS,
                                  "coordination methods of every run, comma list of: "
                                  f"{', '.join(coordination.COORDINATIONS)}")
  enemies: tuple[str, ...] = _arg(("paper",), "enemies, comma list of: "
                                              f"{', '.join(train_config.ENEMY_MODES)}")
  seeds: tuple[int, ...] = _arg((0, 1, 2), "training seeds, one run each: "
                                           f"{train_config.SEEDS_FORMAT}")
  grid: str = _arg("", "run arguments, ';'-separated FIELD=VALUE[,VALUE...] (any argument "
                       "of python -m mjsoccer.train); several values are swept, except "
                       "for list arguments, whose one value is the comma list")
  run_preset: str = _arg("default", "the mjsoccer.train preset each run starts from")
  executor: str = _arg("local", "'local' (worker processes here) or 'ray' (Ray tasks; "
                                "pip install -e '.[ray]')")
  address: str | None = _arg(None, "Ray cluster address for --executor ray (default: start "
                                   "a local Ray)")
  workers: int = _arg(2, "runs at once: local worker processes, or CPUs of a local Ray "
                         "(one per run)")
  kind: str = _arg("train", "the runs: 'train' (python -m mjsoccer.train) or 'deeprl' (python "
                            "-m mjsoccer.deeprl agents, its grid over that command's "
                            "arguments, tested against the paper's enemy; --methods and "
                            "--run-preset are train's)")

  FIXED_BY_SWEEP: typing.ClassVar[dict[str, str]] = {
      "seeds": "seeds", "methods": "methods", "enemy_mode": "enemies", "out": "out",
      "workers": "workers", "preset": "run-preset"}

  def __post_init__(self):
    check_choice("preset", self.preset, PRESETS)
    check_choice("kind", self.kind, KINDS)
    if self.kind == "deeprl" and tuple(self.enemies) != ("paper",):
      raise ValueError(f"a deeprl sweep tests against the paper's enemy only; drop --enemies "
                       f"{','.join(self.enemies)}")
    unknown = [m for m in self.methods if m not in coordination.COORDINATIONS]
    if unknown or not self.methods:
      raise ValueError(f"unknown method(s) {unknown}; choose from: "
                       f"{', '.join(coordination.COORDINATIONS)}")
    unknown = [e for e in self.enemies if e not in train_config.ENEMY_MODES]
    if unknown or not self.enemies:
      raise ValueError(f"unknown enemies {unknown}; choose from: "
                       f"{', '.join(train_config.ENEMY_MODES)}")
    if not self.seeds or len(set(self.seeds)) != len(self.seeds) or min(self.seeds) < 0:
      raise ValueError(f"seeds={self.seeds!r} must be distinct non-negative integers")
    check_choice("run_preset", self.run_preset, train_config.PRESETS)
    check_choice("executor", self.executor, EXECUTORS)
    if self.workers < 1:
      raise ValueError(f"workers={self.workers} must be a positive integer")
    if self.address and self.executor != "ray":
      raise ValueError(f"--address {self.address} is a Ray cluster's: add --executor ray, "
                       "or drop --address to run here")
    parse_grid(self.grid, self.kind)  # Refuses a bad grid before anything runs.

  def sweep_name(self) -> str:
    """The default folder's name: the same arguments, the same name (so the
    same command resumes its sweep)."""
    return f"sweep-{self.preset}-{files.arguments_digest(self.to_json(), RESUMABLE_DIFFERENCES)}"

  def to_json(self) -> dict:
    return cli.to_json(self)


# A smoke sweep: quick runs shrunk further (seconds each).
TINY_GRID = ("qg_steps=1200;qr_steps=600;coord_steps=800;eval_trials=2;time_limit_steps=80;"
             "train_time_limit_steps=80;curve_interval=400;checkpoint_interval=400;"
             "n_bootstrap=200;greedy_trials=0;gap_trials=0;sample_trials=0;"
             "reference_policies=;easy_eval_distance=0.4")
# The comparison tests where the learned methods shoot: easy missions at
# 0.4 m (from random starts none does, so there is nothing to compare), and
# leaves out the rendered transfer-gap check (the default run measures it).
COMPARE_GRID = "eval_mission_distance=0.4;easy_eval_distance=none;gap_trials=0"
DEEP_GRID = ("algo=ppo,recurrent_ppo,dqn;observation=state,features;task=shoot,shoot_avoid;"
             "steps=300000,1500000")
PRESETS = {
    "default": {},
    "compare": dict(methods=tuple(coordination.COORDINATIONS),
                    enemies=("paper", "goalkeeper", train_config.LEARNED_ENEMY),
                    seeds=(0, 1, 2, 3, 4), grid=COMPARE_GRID),
    "tiny": dict(methods=("only_qg", "sum"), seeds=(0, 1), run_preset="quick", grid=TINY_GRID),
    # The deep-RL comparison of issue 20: each agent on the paper's states and
    # the camera's features, in shoot and shoot_avoid, at the tabular budget and 5x.
    "deep": dict(kind="deeprl", seeds=(0, 1, 2), grid=DEEP_GRID),
}


def parse_args(argv=None) -> SweepArgs:
  """SweepArgs from the command line: a preset, then any field overridden."""
  return cli.parse_preset_args(
      SweepArgs, PRESETS, train_config.parse_value, prog="python -m mjsoccer.sweep",
      description="Run a grid of training runs (methods x enemies x seeds x run "
                  "arguments), each in its own folder, and tabulate them with 95% CIs "
                  "across seeds.",
      aliases={"methods": ["--method"], "enemies": ["--enemy"]}, argv=argv)
