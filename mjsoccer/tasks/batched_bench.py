"""Speed of the batched physics against bare MuJoCo, in control steps per second.

``python -m mjsoccer.tasks.batched_bench`` prints a JSON table for N in 64,
128 and 256 simulations. Every rate counts control steps (10 substeps of
1/300 s) summed over the simulations. Each measurement places the objects by
`placement.random_placement` and drives the robots (and in the bare runs the
enemies too) with random actions drawn beforehand:

* `bare_batch_steps_per_s`: `mujoco.batch.Batch.step(nstep=10)` alone;
* `batched_physics_steps_per_s`: `BatchedSoccerPhysics.step` (motors, the
  enemy's behaviour, goal and per-substep collision events) plus
  `camera_poses` and `body_frames`, what perception reads each step;
* `single_data_steps_per_s`: one MjData, ``mj_step(m, d, 10)``, for reference.

The machine may be shared and noisy: `compare` alternates the bare and the
batched runs step by step, on two batches of the same placements.
"""

from __future__ import annotations

import argparse
import json
import time

import mujoco
import numpy as np

from mjsoccer.tasks import actions
from mjsoccer.tasks import model as names
from mjsoccer.tasks import placement
from mjsoccer.tasks import soccer
from mjsoccer.tasks.batched import BatchedSoccerPhysics

DEFAULT_NUM_ENVS = (64, 128, 256)
WARMUP_STEPS = 5


def _placed_batch(task: str, num_envs: int, nthread: int, seed: int) -> BatchedSoccerPhysics:
  sims = BatchedSoccerPhysics(task, num_envs, nthread=nthread, seed=seed)
  kind = sims.kind
  poses = placement.random_placements(np.random.default_rng(seed), num_envs,
                                      with_ball=kind.with_ball, with_enemy=kind.with_enemy)
  sims.place(np.arange(num_envs), poses)
  return sims


def _random_actions(seed: int, steps: int, num_envs: int) -> np.ndarray:
  return np.random.default_rng(seed + 1).integers(actions.NUM_ACTIONS, size=(steps, num_envs))


def _time_bare(sims: BatchedSoccerPhysics, robot_actions: np.ndarray) -> float:
  """Seconds per control step of `Batch.step` with every motor set from actions."""
  batch, ctrl = sims.batch, sims.batch.bind("ctrl")
  # The enemies replay the robots' actions, reversed along the batch.
  motors = actions.MOTOR_SIGNS[robot_actions] * names.MOTOR_SPEED
  controls = np.concatenate([motors, motors[:, ::-1]], axis=2)[..., :sims.model.nu]
  start = time.perf_counter()
  for control in controls:
    ctrl[:] = control
    batch.step(nstep=sims.substeps)
  return (time.perf_counter() - start) / len(controls)


def _time_batched(sims: BatchedSoccerPhysics, robot_actions: np.ndarray) -> float:
  """Seconds per control step of `step` plus what perception reads."""
  start = time.perf_counter()
  for step_actions in robot_actions:
    sims.step(step_actions)
    sims.camera_poses()
    sims.body_frames()
  return (time.perf_counter() - start) / len(robot_actions)


def bare_batch_steps_per_s(task: str = "shoot_avoid", num_envs: int = 128, nthread: int = 2,
                           steps: int = 200, seed: int = 0) -> float:
  """Control steps per second of bare `Batch.step(nstep=10)`, all simulations."""
  sims = _placed_batch(task, num_envs, nthread, seed)
  _time_bare(sims, _random_actions(seed, WARMUP_STEPS, num_envs))
  return num_envs / _time_bare(sims, _random_actions(seed, steps, num_envs))


def batched_physics_steps_per_s(task: str = "shoot_avoid", num_envs: int = 128,
                                nthread: int = 2, steps: int = 200, seed: int = 0) -> float:
  """Control steps per second of `BatchedSoccerPhysics.step` with the poses read."""
  sims = _placed_batch(task, num_envs, nthread, seed)
  _time_batched(sims, _random_actions(seed, WARMUP_STEPS, num_envs))
  return num_envs / _time_batched(sims, _random_actions(seed, steps, num_envs))


def single_data_steps_per_s(task: str = "shoot_avoid", steps: int = 1000, seed: int = 0) -> float:
  """Control steps per second of one MjData with ``mj_step(m, d, 10)``."""
  kind = soccer.TASK_KINDS[task]
  physics = soccer.make_physics(kind)
  poses = placement.random_placement(np.random.default_rng(seed), with_ball=kind.with_ball,
                                     with_enemy=kind.with_enemy)
  for name, (x, y, yaw) in poses.items():
    physics.set_pose(name, x, y, yaw)
  model, data = physics.model.ptr, physics.data.ptr
  signs = actions.MOTOR_SIGNS[_random_actions(seed, steps, model.nu // 2)].reshape(steps, -1)
  controls = signs * names.MOTOR_SPEED
  start = time.perf_counter()
  for control in controls:
    data.ctrl[:] = control
    mujoco.mj_step(model, data, soccer.PHYSICS_SUBSTEPS)
  return steps / (time.perf_counter() - start)


def compare(task: str = "shoot_avoid", num_envs: int = 128, nthread: int = 2,
            steps: int = 200, seed: int = 0) -> dict:
  """Bare and batched rates on the same trajectories, step by step.

  Two batches start from the same placements; at every control step the
  batched one steps, then the bare one steps with the motor commands the
  batched one set (its robots' and its enemies'), so both integrate the same
  trajectories and the difference is what `step` adds. Alternating at every
  step makes the load of a shared machine weigh on both alike.
  """
  bare_sims = _placed_batch(task, num_envs, nthread, seed)
  sims = _placed_batch(task, num_envs, nthread, seed)
  bare_ctrl, ctrl = bare_sims.batch.bind("ctrl"), sims.batch.bind("ctrl")
  robot_actions = _random_actions(seed, steps + WARMUP_STEPS, num_envs)
  bare_seconds = batched_seconds = 0.0
  for t, step_actions in enumerate(robot_actions):
    seconds = _time_batched(sims, step_actions[None])
    bare_ctrl[:] = ctrl
    start = time.perf_counter()
    bare_sims.batch.step(nstep=sims.substeps)
    if t >= WARMUP_STEPS:
      batched_seconds += seconds
      bare_seconds += time.perf_counter() - start
  bare_rate, batched_rate = num_envs * steps / bare_seconds, num_envs * steps / batched_seconds
  return dict(task=task, num_envs=num_envs, nthread=nthread, steps=steps,
              bare_batch_steps_per_s=round(bare_rate),
              batched_physics_steps_per_s=round(batched_rate),
              batched_over_bare=round(batched_rate / bare_rate, 3))


def main(argv=None) -> int:
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument("--task", default="shoot_avoid", choices=list(soccer.TASK_KINDS))
  parser.add_argument("--num-envs", type=int, nargs="+", default=list(DEFAULT_NUM_ENVS))
  parser.add_argument("--nthread", type=int, default=2)
  parser.add_argument("--steps", type=int, default=200, help="control steps per measurement")
  args = parser.parse_args(argv)
  rows = [compare(args.task, n, args.nthread, args.steps) for n in args.num_envs]
  single = single_data_steps_per_s(args.task, steps=5 * args.steps)
  print(json.dumps(dict(rows=rows, single_data_steps_per_s=round(single)), indent=2))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
