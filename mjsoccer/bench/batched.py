"""Speed of the batched physics against bare MuJoCo, in control steps per second.

``python -m mjsoccer.bench.batched`` prints a JSON table for N in 64,
128 and 256 simulations. Every rate counts control steps (the model's substeps
of 1/30 s: 5 of 1/150 s) summed over the simulations. Each measurement places the objects by
`placement.random_placement` and drives the robots (and in the bare runs the
enemies too) with random actions drawn beforehand:

* `bare_batch_steps_per_s`: `mujoco.batch.Batch.step(nstep=10)` alone;
* `batched_physics_steps_per_s`: `BatchedSoccerPhysics.step` (motors, the
  enemy's behaviour, goal and per-substep collision events) plus
  `camera_poses` and `body_frames`, what perception reads each step;
* `single_data_steps_per_s`: one MjData, ``mj_step(m, d, substeps)``, for reference.

The machine may be shared and noisy: `compare` alternates the bare and the
batched runs step by step, on two batches of the same placements, and
`compare_models` alternates two models (today's and another commit's or
folder's) round by round, for one MjData and for a batch, and reports the
ratio of their rates in each round.
"""

from __future__ import annotations

import json
import time

import mujoco
import numpy as np
from mujoco import batch as mj_batch

from mjsoccer import cli
from mjsoccer import paper
from mjsoccer.tasks import model as names
from mjsoccer.tasks import placement
from mjsoccer.tasks import soccer
from mjsoccer.tasks.batched import BatchedSoccerPhysics

DEFAULT_NUM_ENVS = (64, 128, 256)
WARMUP_STEPS = 5


def scene_model(task: str, models: str | None = None) -> mujoco.MjModel:
  """A task's compiled scene from the package's models or the folder ``models``."""
  kind = soccer.TASK_KINDS[task]
  return mujoco.MjModel.from_xml_string(
      names.scene_xml(with_ball=kind.with_ball, with_enemy=kind.with_enemy, models=models))


def _place_data(model: mujoco.MjModel, data: mujoco.MjData, poses: dict) -> None:
  """Puts each object of ``poses`` ({name: (x, y, yaw)}) at rest on the floor."""
  mujoco.mj_resetData(model, data)
  for name, (x, y, yaw) in poses.items():
    adr = model.jnt_qposadr[model.joint(names.FREE_JOINT_NAMES[name]).id]
    z = names.BALL_RADIUS if name == names.BALL else 0.0
    data.qpos[adr:adr + 7] = (x, y, z, np.cos(yaw / 2), 0, 0, np.sin(yaw / 2))
  mujoco.mj_forward(model, data)


def _placed_batch(task: str, num_envs: int, nthread: int, seed: int) -> BatchedSoccerPhysics:
  sims = BatchedSoccerPhysics(task, num_envs, nthread=nthread)
  kind = sims.kind
  rng = np.random.default_rng(seed)
  poses = placement.random_placements(rng, num_envs, with_ball=kind.with_ball,
                                      with_enemy=kind.with_enemy)
  sims.place(np.arange(num_envs), poses, rng.integers(2**63, size=num_envs))
  return sims


def _random_actions(seed: int, steps: int, num_envs: int) -> np.ndarray:
  return np.random.default_rng(seed + 1).integers(paper.NUM_ACTIONS, size=(steps, num_envs))


def _time_bare(sims: BatchedSoccerPhysics, robot_actions: np.ndarray) -> float:
  """Seconds per control step of `Batch.step` with every motor set from actions."""
  batch, ctrl = sims.batch, sims.batch.bind("ctrl")
  # The enemies replay the robots' actions, reversed along the batch.
  motors = paper.MOTOR_SIGNS[robot_actions] * names.MOTOR_SPEED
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
  signs = paper.MOTOR_SIGNS[_random_actions(seed, steps, model.nu // 2)].reshape(steps, -1)
  controls = signs * names.MOTOR_SPEED
  substeps = soccer.substeps_for(model.opt.timestep)
  start = time.perf_counter()
  for control in controls:
    data.ctrl[:] = control
    mujoco.mj_step(model, data, substeps)
  return steps / (time.perf_counter() - start)


class _ModelRunner:
  """One model's single MjData and batch, placed alike, stepped by random motors."""

  def __init__(self, model: mujoco.MjModel, task: str, num_envs: int, nthread: int, seed: int):
    kind = soccer.TASK_KINDS[task]
    rng = np.random.default_rng(seed)
    poses = placement.random_placements(rng, num_envs, with_ball=kind.with_ball,
                                        with_enemy=kind.with_enemy)
    self.model, self.substeps = model, soccer.substeps_for(model.opt.timestep)
    self.data = mujoco.MjData(model)
    _place_data(model, self.data, {name: pose[0] for name, pose in poses.items()})
    self.batch = mj_batch.Batch(model, num_envs, nthread, persistent=True)
    # Batch.get_data gives a copy: each placement goes in through the bound qpos.
    qpos, scratch = self.batch.bind("qpos"), mujoco.MjData(model)
    for env in range(num_envs):
      _place_data(model, scratch, {name: pose[env] for name, pose in poses.items()})
      qpos[env] = scratch.qpos
    self.batch.forward()
    self._ctrl = self.batch.bind("ctrl")
    self._seed = seed

  def _controls(self, steps: int, columns: int, round_index: int) -> np.ndarray:
    signs = paper.MOTOR_SIGNS[_random_actions(self._seed + 7919 * (round_index + 1), steps,
                                                columns * self.model.nu // 2)]
    return signs.reshape(steps, columns, -1) * names.MOTOR_SPEED

  def time_single(self, steps: int, round_index: int) -> float:
    controls = self._controls(steps, 1, round_index)[:, 0]
    start = time.perf_counter()
    for control in controls:
      self.data.ctrl[:] = control
      mujoco.mj_step(self.model, self.data, self.substeps)
    return time.perf_counter() - start

  def time_batch(self, steps: int, round_index: int) -> float:
    controls = self._controls(steps, self._ctrl.shape[0], round_index)
    start = time.perf_counter()
    for control in controls:
      self._ctrl[:] = control
      self.batch.step(nstep=self.substeps)
    return time.perf_counter() - start


def compare_models(reference: str | None, candidate: str | None = None, *,
                   task: str = "shoot_avoid", steps: int = 300, rounds: int = 7,
                   num_envs: int = 128, nthread: int = 2, seed: int = 0) -> dict:
  """Bare physics of two models, timed in alternation on the same placements.

  ``reference`` and ``candidate`` are folders with field.xml and robot.xml
  (None: the package's own models). Each round times ``steps`` control steps
  of one MjData, then of a batch of ``num_envs``, for each model in turn (the
  order alternating between rounds), with the same random motor commands for
  both; a control step is each model's own substeps of 1/30 s. The ratios
  (candidate's control steps/s over the reference's) are per round, so a
  machine whose speed drifts weighs on both alike; their median is the figure.
  """
  runners = {"reference": _ModelRunner(scene_model(task, reference), task, num_envs,
                                       nthread, seed),
             "candidate": _ModelRunner(scene_model(task, candidate), task, num_envs,
                                       nthread, seed)}
  for runner in runners.values():  # Warm-up.
    runner.time_single(WARMUP_STEPS, -1)
    runner.time_batch(WARMUP_STEPS, -1)
  seconds = {name: {"single": [], "batch": []} for name in runners}
  for round_index in range(rounds):
    order = list(runners) if round_index % 2 == 0 else list(runners)[::-1]
    for name in order:
      seconds[name]["single"].append(runners[name].time_single(steps, round_index))
    for name in order:
      seconds[name]["batch"].append(runners[name].time_batch(steps, round_index))
  report = {"task": task, "steps": steps, "rounds": rounds, "num_envs": num_envs,
            "nthread": nthread,
            "substeps": {name: runner.substeps for name, runner in runners.items()}}
  for kind, count in (("single", 1), ("batch", num_envs)):
    ref, cand = (np.array(seconds[name][kind]) for name in ("reference", "candidate"))
    ratios = ref / cand
    report[kind] = {
        "reference_steps_per_s": round(float(np.median(count * steps / ref)), 1),
        "candidate_steps_per_s": round(float(np.median(count * steps / cand)), 1),
        "candidate_over_reference": round(float(np.median(ratios)), 3),
        "ratio_range": [round(float(ratios.min()), 3), round(float(ratios.max()), 3)],
    }
  return report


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
  parser = cli.Parser(prog="python -m mjsoccer.bench.batched", description=__doc__.splitlines()[0])
  parser.add_argument("--task", default="shoot_avoid", choices=list(soccer.TASK_KINDS),
                      help="task to step (default: shoot_avoid)")
  parser.add_argument("--num-envs", type=int, nargs="+", default=list(DEFAULT_NUM_ENVS),
                      help="batch sizes to measure, one row each")
  parser.add_argument("--nthread", type=int, default=2,
                      help="threads of mujoco.batch stepping the batch")
  parser.add_argument("--steps", type=int, default=200, help="control steps per measurement")
  args = parser.parse_args(argv)
  rows = [compare(args.task, n, args.nthread, args.steps) for n in args.num_envs]
  single = single_data_steps_per_s(args.task, steps=5 * args.steps)
  print(json.dumps(dict(rows=rows, single_data_steps_per_s=round(single)), indent=2))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
