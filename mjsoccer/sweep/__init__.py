"""Sweeps: grids of training runs on one machine or a Ray cluster.

``python -m mjsoccer.sweep`` expands methods x enemies x seeds x a grid of
`python -m mjsoccer.train` arguments into runs (`grid.expand`), each a
`TrainArgs` run in its own folder ``<out>/runs/<run id>`` by an executor
(`executors`: local worker processes, or Ray tasks), and tabulates the
finished ones with 95% intervals across seeds (`table`). Finished runs are
never redone; an interrupted run resumes from its checkpoints.
"""

from mjsoccer.sweep.config import SweepArgs
from mjsoccer.sweep.config import parse_args
from mjsoccer.sweep.runner import run

__all__ = ["SweepArgs", "parse_args", "run"]
