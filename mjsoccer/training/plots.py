"""The learning-curve plots: mean over seeds with a band, per table and test,
written atomically as PNG."""

from __future__ import annotations

import dataclasses
import io
import os
import pathlib
from collections.abc import Mapping
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from mjsoccer import atomic
from mjsoccer import stats
from mjsoccer.training.results_json import ABLATION
from mjsoccer.training.results_json import REFERENCE

# Learning-curve point keys (the x axis and the plotted values).
STEP_KEY = "step"
MISSION_DISTANCE = "mission_distance"
CURVE_COLORS = {"learn": "tab:blue", "scratch": "tab:orange",
                "qg": "tab:green", "qr": "tab:red"}
DESIGN_CURVE_COLORS = {"learn": "tab:cyan", "scratch": "tab:brown", "qg": "tab:purple"}
"""The same tables learned on a memory design (``name@design``)."""
BAND_ALPHA = 0.2
MISSION_DISTANCE_LIMITS_M = (0.0, 2.5)
"""The mission-distance axis: from the goal to past the curriculum's 2 m."""
FIGURE_DPI = 120
PANEL_SIZE_INCHES = (5.5, 4.0)
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


# Learning curves: curve name -> training seed -> points, each a dict with
# "step", "episodes" and the metrics ("shoot_rate" in %, None where absent).
CurvePoints = Sequence[Mapping[str, Any]]
Curves = Mapping[str, Mapping[int, CurvePoints]]


# Learning curves.

@dataclasses.dataclass(frozen=True)
class CurvePanel:
  """One plot panel: a metric of some curves against training steps."""
  title: str
  metric: str  # a learning-curve point key
  ylabel: str
  names: tuple[str, ...]  # curve names, one line each
  twin_metric: str | None = None  # drawn dashed on a right-hand axis
  twin_ylabel: str = ""
  twin_ylim: tuple[float, float] | None = None  # fixed, so a flat line is not zoomed into
  lines: Mapping[str, float] = dataclasses.field(default_factory=dict)  # label -> level
  # name -> (color, linestyle), instead of the table colours and suffix styles
  styles: Mapping[str, tuple[str, str]] = dataclasses.field(default_factory=dict)
  xscale: str = "linear"  # "log" spreads curves of budgets that differ by multiples
  legend: bool = True


MAX_LEGEND_INSIDE = 4
"""A panel's legend of more entries goes below it, where it covers no curve."""


def _seed_series(points: CurvePoints,
                 metric: str) -> tuple[np.ndarray, np.ndarray]:
  kept = sorted((p[STEP_KEY], p[metric]) for p in points
                if p.get(metric) is not None)
  steps, values = zip(*kept) if kept else ((), ())
  return np.asarray(steps, float), np.asarray(values, float)


TRIALS_KEY = "trials"
"""A behaviour point's trial count: a point resting on one trial is circled."""


def _draw_single_trial_points(axis, by_seed: Mapping[int, CurvePoints], metric: str,
                              color: str, labelled: list[bool]) -> None:
  """Hollow circles on the points that rest on a single trial (0 or 100 %)."""
  points = [(p[STEP_KEY], p[metric]) for seed_points in by_seed.values() for p in seed_points
            if p.get(TRIALS_KEY) == 1 and p.get(metric) is not None]
  if not points:
    return
  steps, values = zip(*points)
  axis.scatter(steps, values, s=30, facecolors="none", edgecolors=color, linewidths=1.0,
               label=None if labelled[0] else "a point resting on one trial")
  labelled[0] = True


def _draw_curve(axis, by_seed: Mapping[int, CurvePoints],
                metric: str, label: str, color: str, linestyle: str) -> bool:
  """Mean over seeds on their common step range, min-max band; drew any?"""
  series = [s for s in (_seed_series(p, metric) for p in by_seed.values())
            if s[0].size]
  if not series:
    return False
  start = max(steps[0] for steps, _ in series)
  stop = min(steps[-1] for steps, _ in series)
  if start > stop:  # no common range: draw the seeds one by one
    for i, (steps, values) in enumerate(series):
      axis.plot(steps, values, color=color, linestyle=linestyle,
                label=label if i == 0 else None, alpha=0.7)
    return True
  grid = np.unique(np.concatenate([steps for steps, _ in series]))
  grid = grid[(grid >= start) & (grid <= stop)]
  values = np.stack([np.interp(grid, s, v) for s, v in series])
  marker = "o" if grid.size == 1 else None
  axis.plot(grid, values.mean(axis=0), color=color, linestyle=linestyle,
            marker=marker, label=f"{label} (n={len(series)})" + (
                ": one point, its trials all started in one interval" if grid.size == 1 else ""))
  if len(series) > 1:
    axis.fill_between(grid, values.min(axis=0), values.max(axis=0),
                      color=color, alpha=BAND_ALPHA, linewidth=0)
  return True


GREEDY_SUFFIX = " greedy"
"""A table's greedy-test curve (random starts): drawn dash-dotted in its table's colour."""
EASY_GREEDY_SUFFIX = " greedy, easy missions"
"""A table's greedy tests from easy missions: drawn dotted in its table's colour."""
_LINESTYLES = {EASY_GREEDY_SUFFIX: ":", GREEDY_SUFFIX: "-."}


def _base_and_style(name: str) -> tuple[str, str]:
  """A curve's table name and line style, from its suffix."""
  for suffix, style in _LINESTYLES.items():
    if name.endswith(suffix):
      return name[:-len(suffix)], style
  return name, "-"


def _color(name: str, index: int) -> str:
  table, design = name.split("@", 1) if "@" in name else (name, None)
  colors = CURVE_COLORS if design is None else DESIGN_CURVE_COLORS
  return colors.get(table, f"C{index % 10}")


def plot_curves(path_png: str | os.PathLike,
                curves: Curves,
                panels: Sequence[CurvePanel]) -> pathlib.Path:
  """A PNG with one panel per `CurvePanel`, side by side.

  Each line is a curve's mean over seeds, interpolated onto the steps where
  every seed has a value, with a shaded min-max band across seeds. Points
  whose value is None are skipped; a panel without data says so.
  """
  if not panels:
    raise ValueError("no panels to plot; pass at least one CurvePanel")
  width, height = PANEL_SIZE_INCHES
  figure = Figure(figsize=(width * len(panels), height), layout="constrained")
  for axis, panel in zip(np.atleast_1d(figure.subplots(1, len(panels))),
                         panels):
    twin = axis.twinx() if panel.twin_metric else None
    drawn = False
    single_labelled = [False]
    for i, name in enumerate(panel.names):
      by_seed = curves.get(name, {})
      base, style = _base_and_style(name)
      color, style = panel.styles.get(name, (_color(base, i), style))
      drawn |= _draw_curve(axis, by_seed, panel.metric, name, color, style)
      _draw_single_trial_points(axis, by_seed, panel.metric, color, single_labelled)
      if twin is not None:
        drawn |= _draw_curve(twin, by_seed, panel.twin_metric,
                             f"{name} {panel.twin_ylabel}", _color(name, i),
                             "--")
    for j, (label, level) in enumerate(panel.lines.items()):
      axis.axhline(level, color=f"C{(j + 5) % 10}", linestyle=":", linewidth=1.5,
                   label=f"{label}: {level:.0f}")
    axis.set(title=panel.title, xlabel="training control steps", ylabel=panel.ylabel,
             xscale=panel.xscale)
    axis.grid(alpha=0.3)
    if twin is not None:
      twin.set_ylabel(f"{panel.twin_ylabel} (dashed)")
      if panel.twin_ylim is not None:
        twin.set_ylim(*panel.twin_ylim)
    if not drawn:
      axis.text(0.5, 0.5, f"no data for {', '.join(panel.names)}",
                ha="center", va="center", transform=axis.transAxes)
      continue
    handles, labels = axis.get_legend_handles_labels()
    if twin is not None:
      more_handles, more_labels = twin.get_legend_handles_labels()
      handles, labels = handles + more_handles, labels + more_labels
    low, high = axis.get_ylim()  # Rates: from 0, and a flat zero line not zoomed into.
    axis.set_ylim(0.0, high if high > 0 else 1.0)
    if panel.legend and len(labels) > MAX_LEGEND_INSIDE:  # Below the panel, not on a curve.
      axis.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2,
                  fontsize="small", frameon=False)
    elif panel.legend:
      axis.legend(handles, labels, loc="best", fontsize="small")
  buffer = io.BytesIO()
  figure.savefig(buffer, format="png", dpi=FIGURE_DPI)
  return atomic.write_bytes(path_png, buffer.getvalue())


def plot_learning_curves(path_png: str | os.PathLike,
                         curves: Curves, *,
                         names: Sequence[str] = (REFERENCE, ABLATION)
                         ) -> pathlib.Path:
  """Shooting rate and collisions per step against training steps."""
  names = tuple(names)
  return plot_curves(path_png, curves, [
      CurvePanel("Shooting rate", stats.SHOOT_RATE, "shooting rate (%)",
                 names),
      CurvePanel("Collisions with the enemy", stats.COLLISIONS_PER_STEP,
                 "collisions / step", names)])


def plot_behaviour_curves(path_png: str | os.PathLike,
                          curves: Curves, *,
                          shoot_names: Sequence[str] = ("qg",),
                          avoid_name: str = "qr",
                          reference_lines: Mapping[str, float] | None = None) -> pathlib.Path:
  """Q^g: shooting rate and mission distance (twin axis), with reference
  shoot rates as dotted lines; Q^r: collisions."""
  return plot_curves(path_png, curves, [
      CurvePanel("Shooting ($Q^g$)", stats.SHOOT_RATE, "shooting rate (%)",
                 tuple(shoot_names), twin_metric=MISSION_DISTANCE,
                 twin_ylabel="mission distance (m)", twin_ylim=MISSION_DISTANCE_LIMITS_M,
                 lines=dict(reference_lines or {})),
      CurvePanel("Avoiding ($Q^r$)", stats.COLLISIONS_PER_STEP,
                 "collisions / step", (avoid_name,))])
