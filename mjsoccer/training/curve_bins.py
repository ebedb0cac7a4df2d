"""The behaviour curve's points: training trials counted by when they started.

Counting trials as they end biases a curve: quick successes end first (so it
starts near 100 %), and failures that run to the time limit arrive in
batches (dips). `StartBins` puts each trial in the curve interval its first
step falls in and gives the interval's point once every trial started in it
has ended. An interval in which a trial was cut by the end of training gives
no point: its trials that did end are the short ones, the goals, so its rate
would climb towards 100 % at the end of every curve.
"""

from __future__ import annotations

import numpy as np

from mjsoccer.rollout import loop

MIN_POINTS = 10
"""A table's curve has at least this many intervals (a short budget's narrower)."""

# One bin: [running, trials, successes, steps, collisions, mission distance at its
# first start, trials cut by the budget].
_RUNNING, _TRIALS, _SUCCESSES, _STEPS, _COLLISIONS, _DISTANCE, _CUT = range(7)


def curve_interval(interval: int, budget: int) -> int:
  """The interval of a table's curve: ``interval``, or narrower so that a
  short budget still has `MIN_POINTS` of them."""
  return max(1, min(interval, budget // MIN_POINTS))


class StartBins:
  """Trials binned by the training step at which they started."""

  def __init__(self, interval: int, num_envs: int, state: dict | None = None):
    self.interval = interval
    self.bins: dict[int, list] = {}
    self.started_in = np.full(num_envs, -1, np.int64)  # Env -> its running trial's bin.
    if state is not None:
      if state["interval"] != interval:
        raise ValueError(f"a curve checkpointed at interval {state['interval']} cannot go on "
                         f"at {interval}")
      self.bins = {int(b): (list(v) + [0])[:7] for b, v in state["bins"].items()}
      self.started_in[:] = state["started_in"]

  def state(self) -> dict:
    """For the checkpoint (JSON)."""
    return dict(interval=self.interval, bins={str(b): v for b, v in self.bins.items()},
                started_in=self.started_in.tolist())

  def start(self, index: int, step: int, mission_distance: float | None) -> None:
    """Environment ``index`` starts a trial at training step ``step``."""
    key = step // self.interval
    entry = self.bins.setdefault(key, [0, 0, 0, 0, 0, mission_distance, 0])
    entry[_RUNNING] += 1
    self.started_in[index] = key

  def abandon(self, index: int, cut: bool = True) -> None:
    """Environment ``index``'s trial counts in no point: it was cut by the end
    of training (``cut``: then its interval gives no point either), or it
    says nothing of the robot (a physics fault)."""
    if self.started_in[index] >= 0:
      entry = self.bins[int(self.started_in[index])]
      entry[_RUNNING] -= 1
      entry[_CUT] += int(cut)
      self.started_in[index] = -1

  def end(self, index: int, outcome: loop.TrialOutcome) -> None:
    """Environment ``index``'s trial ended."""
    if self.started_in[index] < 0:  # Started before the bins were kept (an older checkpoint).
      return
    entry = self.bins[int(self.started_in[index])]
    entry[_RUNNING] -= 1
    entry[_TRIALS] += 1
    entry[_SUCCESSES] += int(outcome.success)
    entry[_STEPS] += outcome.steps
    entry[_COLLISIONS] += outcome.collisions
    self.started_in[index] = -1

  def points(self, step: int, *, shoot: bool, avoid: bool, final: bool = False) -> list[dict]:
    """The points of the intervals completed by training step ``step``, in
    order (with ``final``: every interval, of the trials that ended)."""
    done = []
    for key in sorted(self.bins):
      entry = self.bins[key]
      if not final and ((key + 1) * self.interval > step or entry[_RUNNING]):
        break
      del self.bins[key]
      if entry[_TRIALS] and not entry[_CUT]:
        done.append(dict(
            step=min((key + 1) * self.interval, step), trials=entry[_TRIALS],
            shoot_rate=100.0 * entry[_SUCCESSES] / entry[_TRIALS] if shoot else None,
            collisions_per_step=(entry[_COLLISIONS] / entry[_STEPS]
                                 if avoid and entry[_STEPS] else None),
            mission_distance=entry[_DISTANCE]))
    return done


class StepRates:
  """Collisions per control step, counted in the interval each step falls in.

  A rate per step has no bias to undo by when trials started (a trial that
  ends quickly weighs in by its steps only), and a job whose trials all run
  to their time limit together (Q^r's, in avoid) still gets a point per
  interval rather than one per wave of trials.
  """

  def __init__(self, interval: int, state: dict | None = None):
    self.interval = interval
    self.bins: dict[int, list[int]] = {}  # Interval -> [steps, collision steps].
    if state is not None:
      if state["interval"] != interval:
        raise ValueError(f"a curve checkpointed at interval {state['interval']} cannot go on "
                         f"at {interval}")
      self.bins = {int(k): list(v) for k, v in state["bins"].items()}

  def state(self) -> dict:
    """For the checkpoint (JSON)."""
    return dict(interval=self.interval, bins={str(k): v for k, v in self.bins.items()})

  def add(self, first_step: int, steps: int, collisions: int) -> None:
    """``steps`` control steps from training step ``first_step`` on, ``collisions``
    of them with contact (one control step of a batch: all in one interval)."""
    entry = self.bins.setdefault(first_step // self.interval, [0, 0])
    entry[0] += steps
    entry[1] += collisions

  def points(self, step: int, final: bool = False) -> list[dict]:
    """The points of the intervals completed by training step ``step`` (with
    ``final``: the last, partial one too), in order."""
    done = []
    for key in sorted(self.bins):
      if not final and (key + 1) * self.interval > step:
        break
      steps, collisions = self.bins.pop(key)
      if steps:
        done.append(dict(step=min((key + 1) * self.interval, step), control_steps=steps,
                         collisions_per_step=collisions / steps))
    return done
