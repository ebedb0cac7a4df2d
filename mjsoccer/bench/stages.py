"""Where a batched trainer step goes: microseconds per control step, by stage.

The trainer of `mjsoccer.bench.speed` (a table learned in one task on the
batched simulator) runs with each stage's function wrapped in a timer that
counts its own time, less that of the timed stages it calls: the stages are
exclusive, so they add up to the time inside the trial loop's iterations.
Nothing in the training code is changed; the wrappers are on this run's
objects only.

  MuJoCo's batched rollout (physics), the enemy's behaviour, the projection
  of the camera's features from poses, the quantisers and memory
  (perception), the Q update with replay, the action choice (eq. 6), the
  held actions, trial starts (placement), and the loop's own bookkeeping.
"""

from __future__ import annotations

import time

STAGES = ("physics", "enemy", "projection", "perception", "q_update", "choice", "holds",
          "trial_starts", "loop")
"""The stages, in the order a report lists them."""


class _ExclusiveTimer:
  """Seconds per stage, each call's own time less its timed callees'."""

  def __init__(self):
    self.seconds = dict.fromkeys(STAGES, 0.0)
    self._children = [0.0]  # Time of timed callees, per open call.

  def wrap(self, function, stage: str):
    def timed(*args, **kwargs):
      self._children.append(0.0)
      start = time.perf_counter()
      try:
        return function(*args, **kwargs)
      finally:
        elapsed = time.perf_counter() - start
        self.seconds[stage] += elapsed - self._children.pop()
        self._children[-1] += elapsed
    return timed


class _TimedBatch:
  """A `mujoco.batch.Batch` whose stepping calls are timed as physics."""

  def __init__(self, batch, timer: _ExclusiveTimer):
    self._batch = batch
    self.rollout = timer.wrap(batch.rollout, "physics")
    self.step = timer.wrap(batch.step, "physics")
    self.forward = timer.wrap(batch.forward, "physics")
    self.reset = timer.wrap(batch.reset, "physics")

  def __getattr__(self, name):
    return getattr(self._batch, name)


def instrument(runner, learner) -> _ExclusiveTimer:
  """Wraps the stages of ``runner`` (a `TrialRunner` over a `BatchedVectorEnv`)
  and ``learner`` in one timer; returns it."""
  timer = _ExclusiveTimer()
  env = runner.env
  physics = env.physics
  physics._batch = _TimedBatch(physics._batch, timer)
  if physics._enemy is not None:
    physics._enemy.motors = timer.wrap(physics._enemy.motors, "enemy")
  env._projector = _CallTimed(env._projector, timer, "projection")
  env._perception = _CallTimed(env._perception, timer, "perception")
  learner.update = timer.wrap(learner.update, "q_update")
  learner.choose = timer.wrap(learner.choose, "choice")
  for name in ("needs_decision", "finish", "start", "tick", "drop"):
    setattr(runner.holds, name, timer.wrap(getattr(runner.holds, name), "holds"))
  runner._start_waiting = timer.wrap(runner._start_waiting, "trial_starts")
  runner.step = timer.wrap(runner.step, "loop")
  return timer


class _CallTimed:
  """An object whose calls are timed as ``stage``; other attributes pass through."""

  def __init__(self, target, timer: _ExclusiveTimer, stage: str):
    self._call = timer.wrap(target.__call__, stage)
    self._target = target

  def __call__(self, *args, **kwargs):
    return self._call(*args, **kwargs)

  def __getattr__(self, name):
    return getattr(self._target, name)


def measure(task: str = "shoot_avoid", steps: int = 60_000, num_envs: int = 128,
            threads: int = 2, seed: int = 0) -> dict:
  """The trainer's stages over ``steps`` control steps (after a warm-up):
  microseconds per control step and share of each, their sum, and the
  trainer's own wall time per step measured around the same run."""
  from mjsoccer.bench import speed
  runner, learner = speed.trainer(task, num_envs, threads, seed)
  warmed = speed.warm_up(runner)
  timer = instrument(runner, learner)
  start = time.perf_counter()
  runner.run(budget=warmed + steps)
  wall = time.perf_counter() - start
  done = runner.total_steps - warmed
  total = sum(timer.seconds.values())
  return {
      "task": task, "num_envs": num_envs, "threads": threads, "control_steps": done,
      "us_per_step": {stage: round(1e6 * s / done, 2) for stage, s in timer.seconds.items()},
      "share": {stage: round(s / total, 3) for stage, s in timer.seconds.items()},
      "stages_us_per_step": round(1e6 * total / done, 2),
      "measured_us_per_step": round(1e6 * wall / done, 2),
      "stages_over_measured": round(total / wall, 3),
  }
