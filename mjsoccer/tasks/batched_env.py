"""The training simulator: N trials in one `mujoco.batch.Batch`, states projected.

`BatchedVectorEnv` is the `VectorEnv` behind ``--sim batched``: the physics of
`mjsoccer.tasks.batched` (the dm_control task's model, substeps and enemy),
the camera's features projected from the poses (`mjsoccer.tasks.projected`)
and the same quantisers and lost/occluded memory as the rendered path
(`mjsoccer.perception`). Nothing is rendered. Trials are placed by
`mjsoccer.tasks.placement`, from the environment's own generator or, for a
`TrialStart` with a seed, from that trial's own generator.
"""

from __future__ import annotations

import numpy as np

from mjsoccer import perception
from mjsoccer.tasks import placement, projected
from mjsoccer.tasks.batched import BatchedSoccerPhysics
from mjsoccer.tasks.vector import VectorStep

_SPACES = {"shoot": ("g",), "avoid": ("r",), "shoot_avoid": ("g", "r", "c")}


class BatchedVectorEnv:
  """``num_envs`` soccer simulations stepped together, with projected states.

  Args:
    task: "shoot", "avoid" or "shoot_avoid".
    num_envs: simulations in the batch.
    seed: seeds the placements, the enemy and the initial lost sides.
    nthread: physics threads.
    enemy_mode: as `mjsoccer.tasks.TaskOptions.enemy_mode`.
    image_width, image_height: the camera image the states are projected into.
    perception_config: thresholds and quantiser settings (None: defaults).
  """

  def __init__(self, task: str, num_envs: int, *, seed=None, nthread: int = 1,
               enemy_mode: str = "paper", image_width: int = 80, image_height: int = 60,
               perception_config: perception.PerceptionConfig | None = None):
    self._rng = np.random.default_rng(seed)
    enemy_seed = self._rng.integers(2**63)
    self.physics = BatchedSoccerPhysics(task, num_envs, nthread=nthread, enemy_mode=enemy_mode,
                                        seed=enemy_seed)
    self.task = task
    self.num_envs = int(num_envs)
    from mjsoccer.tasks import soccer
    self._projector = projected.make_projector(
        soccer.make_physics(self.physics.kind), width=image_width, height=image_height,
        min_blob_fraction=None if perception_config is None else
        perception_config.thresholds.min_blob_fraction)
    self._perception = perception.BatchPerception(perception_config, n_scenes=num_envs)
    self._states = {space: np.zeros(self.num_envs, np.int64) for space in _SPACES[task]}
    self._kind = self.physics.kind

  # --- Trials -------------------------------------------------------------------

  def start_trials(self, ids, starts) -> None:
    ids = np.asarray(ids, np.int64)
    poses = {name: np.zeros((ids.size, 3)) for name in self.physics.objects}
    sides = np.zeros(ids.size, np.int64)
    for row, start in enumerate(starts):
      rng = self._rng if start.seed is None else np.random.default_rng(start.seed)
      drawn = placement.random_placement(
          rng, with_ball=self._kind.with_ball, with_enemy=self._kind.with_enemy,
          mission_distance=start.mission_distance if self._kind.with_ball else None)
      for name, pose in drawn.items():
        poses[name][row] = pose
      sides[row] = rng.integers(2)  # The robot's "lost" memory starts on a random side.
    self.physics.place(ids, poses)
    self._perception.reset(ids, sides)
    self._perceive(ids)

  def _perceive(self, ids: np.ndarray | None = None) -> None:
    """Projects and quantises scenes ``ids`` (None: all) and stores their states."""
    if ids is not None and ids.size == 0:
      return
    scenes = slice(None) if ids is None else ids
    cam_xpos, cam_xmat = self.physics.camera_poses()
    frames = self.physics.body_frames()
    ball = frames.get("ball")
    enemy = frames.get("enemy")
    features = projected.features_from_poses(
        self._projector, cam_xpos[scenes], cam_xmat[scenes],
        ball_xpos=None if ball is None else ball[0][scenes],
        enemy_xpos=None if enemy is None else enemy[0][scenes],
        enemy_xmat=None if enemy is None else enemy[1][scenes])
    percept = self._perception(features, ids)
    for space, values in self._states.items():
      values[scenes] = getattr(percept, f"state_{space}")

  def observe(self) -> dict[str, np.ndarray]:
    return {space: values.copy() for space, values in self._states.items()}

  def step(self, actions, running) -> VectorStep:
    # Only the running simulations advance: a finished test trial costs nothing.
    events = self.physics.step(np.asarray(actions, np.int64), active=running)
    running = np.asarray(running, bool)
    # A scene that did not move would be perceived the same again (perception
    # is idempotent on one image), so only the running ones are projected.
    self._perceive(None if running.all() else np.flatnonzero(running))
    return VectorStep(self.observe(), events.goal, events.collision)

  # --- Checkpoints ----------------------------------------------------------------

  def checkpointable(self, waiting) -> bool:
    return True

  def get_state(self):
    arrays = {f"physics_{k}": v for k, v in self.physics.get_state().items()}
    memory = self._perception.memory
    arrays |= {f"perception_{k}": getattr(memory, k).copy() for k in memory.FIELDS}
    arrays |= {f"states_{k}": v.copy() for k, v in self._states.items()}
    return arrays, {"rng": self._rng.bit_generator.state}

  def set_state(self, arrays, values) -> None:
    self.physics.set_state({k[len("physics_"):]: np.asarray(v) for k, v in arrays.items()
                            if k.startswith("physics_")})
    memory = self._perception.memory
    for name in memory.FIELDS:
      getattr(memory, name)[:] = arrays[f"perception_{name}"]
    for space, states in self._states.items():
      states[:] = arrays[f"states_{space}"]
    self._rng.bit_generator.state = values["rng"]

  def close(self) -> None:
    pass
