"""The runs of a sweep: one `TrainArgs` per enemy x seed x grid point."""

from __future__ import annotations

import dataclasses
import itertools
import pathlib

from mjsoccer.sweep.config import SweepArgs
from mjsoccer.sweep.config import parse_grid
from mjsoccer.training import config as train_config


@dataclasses.dataclass(frozen=True)
class RunSpec:
  """One run of a sweep.

  Attributes:
    enemy: the enemy it trains and tests against.
    seed: its one training seed.
    point: the swept grid values, (field, value) pairs (empty if nothing is swept).
    args: the whole configuration of the run; the run is a function of it alone.
  """
  enemy: str
  seed: int
  point: tuple[tuple[str, object], ...]
  args: train_config.TrainArgs  # Or a `DeepArgs`, in a deeprl sweep.

  @property
  def kind(self) -> str:
    return "train" if isinstance(self.args, train_config.TrainArgs) else "deeprl"

  @property
  def run_id(self) -> str:
    """The run's folder name: readable, and unique within the sweep."""
    parts = [f"enemy={self.enemy}"] + [f"{k}={v}" for k, v in self.point] + [f"seed={self.seed}"]
    return ",".join(parts)

  @property
  def group(self) -> tuple:
    """What the table pools over seeds: (enemy, grid point)."""
    return (self.enemy, self.point)


ENEMY_SETTINGS = {train_config.LEARNED_ENEMY: dict(gap_trials=0, sample_trials=0)}
"""What an enemy's runs must set: the learned enemy sees through a projected
camera, so its runs record no rendered videos and no transfer gap."""


def runs_dir(out) -> pathlib.Path:
  return pathlib.Path(out) / "runs"


def expand(sweep: SweepArgs) -> list[RunSpec]:
  """Every run of the sweep, in a fixed order: enemy, grid point, seed."""
  grid = parse_grid(sweep.grid, sweep.kind)
  fixed = {k: v[0] for k, v in grid.items() if len(v) == 1}
  swept = {k: v for k, v in grid.items() if len(v) > 1}
  base = dict(train_config.PRESETS[sweep.run_preset])
  specs = []
  for enemy in sweep.enemies:
    for values in itertools.product(*swept.values()):
      point = tuple(zip(swept, values))
      for seed in sweep.seeds:
        spec = RunSpec(enemy, seed, point, args=None)  # type: ignore[arg-type]
        if sweep.kind == "deeprl":
          from mjsoccer.deeprl.config import DeepArgs
          args = DeepArgs(**(fixed | dict(point) | dict(
              seeds=(seed,), out=str(runs_dir(sweep.out) / spec.run_id))))
          specs.append(dataclasses.replace(spec, args=args))
          continue
        args = train_config.TrainArgs(**(base | ENEMY_SETTINGS.get(enemy, {}) | fixed | dict(point) | dict(
            preset=sweep.run_preset, seeds=(seed,), methods=sweep.methods, enemy_mode=enemy,
            workers=1, out=str(runs_dir(sweep.out) / spec.run_id))))
        specs.append(dataclasses.replace(spec, args=args))
  return specs
