"""The training simulator: N trials in one `mujoco.batch.Batch`, states projected.

`BatchedVectorEnv` is the `VectorEnv` behind ``--sim batched``: the physics of
`mjsoccer.tasks.batched` (the dm_control task's model, substeps and enemy),
the camera's features projected from the poses (`mjsoccer.tasks.projected`)
and the same quantisers and lost/occluded memory as the rendered path
(`mjsoccer.perception`). Nothing is rendered. Each trial draws its placement,
its initial lost side and the key of its random events during play (the
enemy's coins and moves, a table player's ties: `mjsoccer.trial_draws`), in
that order, from one generator: the environment's own or, for a `TrialStart`
with a seed, that trial's, as the rendered task draws them. A trial with a
seed then runs the same whatever batch, slot or neighbours it has.

Two enemy modes are tables rather than scripts (self-play,
`mjsoccer.training.selfplay`); both project the enemy's own camera, which
sees the ball, the goal and the robot (its "enemy", the same shape), into
S^c through a perception of its own:

* ``"learned"``: the enemy acts greedily on ``enemy_table`` over its view;
* ``"learner"``: the enemy is the one that learns. `step`'s actions are the
  enemy's and `observe` gives its view as "c"; the robot acts greedily on
  ``robot_table`` over its own S^c.
"""

from __future__ import annotations

import numpy as np

from mjsoccer import paper
from mjsoccer import perception
from mjsoccer import trial_draws
from mjsoccer.checks import check_choice
from mjsoccer.learners import holding
from mjsoccer.perception import features as feature_lib
from mjsoccer.perception import states as state_spaces
from mjsoccer.tasks import enemy as enemy_lib
from mjsoccer.tasks import opponent
from mjsoccer.tasks import placement
from mjsoccer.tasks import projected
from mjsoccer.tasks.batched import BatchedSoccerPhysics
from mjsoccer.tasks.vector import VectorStep

_SPACES = {"shoot": ("g",), "avoid": ("r",), "shoot_avoid": ("g", "r", "c")}
ENEMY_LEARNED = "learned"  # The enemy acts by a learned table.
ENEMY_LEARNER = "learner"  # The enemy learns; the robot acts by a table.
TABLE_ENEMY_MODES = (ENEMY_LEARNED, ENEMY_LEARNER)
ENEMY_MODES = tuple(enemy_lib.ENEMY_MODES) + TABLE_ENEMY_MODES
"""Every enemy of the batched simulator: the scripted ones and the tables."""


class BatchedVectorEnv:
  """``num_envs`` soccer simulations stepped together, with projected states.

  Args:
    task: "shoot", "avoid" or "shoot_avoid".
    num_envs: simulations in the batch.
    seed: seeds the generator of the trials started without a seed of their own.
    nthread: physics threads.
    enemy_mode: as `mjsoccer.tasks.TaskOptions.enemy_mode`, or one of
      `TABLE_ENEMY_MODES` (shoot_avoid only).
    image_width, image_height: the camera image the states are projected into.
    perception_config: thresholds and quantiser settings (None: defaults).
    enemy_table: "learned": the enemy's (3770, 9) Q-table over its S^c.
    robot_table: "learner": the robot's (3770, 9) Q^c.
    max_hold_steps: the table player's hold cap.
    camera_fov_deg: the camera's horizontal angle (default: the perception
      config's, the paper's 30 degrees).
    with_features: also keep the camera's features as vectors
      (`feature_vectors`), for function approximators; off, they cost nothing.
  """

  def __init__(self, task: str, num_envs: int, *, seed=None, nthread: int = 1,
               enemy_mode: str = "paper", image_width: int = perception.pipeline.DEFAULT_IMAGE_WIDTH,
               image_height: int = perception.pipeline.DEFAULT_IMAGE_HEIGHT,
               perception_config: perception.PerceptionConfig | None = None,
               enemy_table: np.ndarray | None = None, robot_table: np.ndarray | None = None,
               max_hold_steps: int = holding.DEFAULT_MAX_HOLD_STEPS,
               camera_fov_deg: float | None = None, with_features: bool = False):
    perception_config = perception.pipeline.for_camera(perception_config, camera_fov_deg)
    self._rng = np.random.default_rng(seed)
    self.enemy_mode = enemy_mode
    self._player = self._table_player(task, enemy_mode, enemy_table, robot_table, num_envs,
                                      max_hold_steps)
    self.physics = BatchedSoccerPhysics(
        task, num_envs, nthread=nthread,
        enemy_mode="static" if self._player is not None else enemy_mode)
    self.task = task
    self.num_envs = int(num_envs)
    from mjsoccer.tasks import soccer
    self._projector = projected.make_projector(
        soccer.make_physics(self.physics.kind), width=image_width, height=image_height,
        min_blob_fraction=perception_config.thresholds.min_blob_fraction,
        horizontal_fov_deg=perception_config.horizontal_fov_deg)
    self._perception = perception.BatchPerception(perception_config, n_scenes=num_envs)
    self._states = {space: np.zeros(self.num_envs, np.int64) for space in _SPACES[task]}
    self._feature_vectors = (np.zeros((self.num_envs, len(feature_lib.VECTOR_FIELDS)),
                                      np.float32) if with_features else None)
    self._kind = self.physics.kind
    self._enemy_perception = (None if self._player is None else
                              perception.BatchPerception(perception_config, n_scenes=num_envs))
    self._enemy_view = np.zeros(self.num_envs, np.int64)  # The enemy's S^c.

  def _table_player(self, task, mode, enemy_table, robot_table, num_envs, max_hold_steps):
    """The side that acts by a table in a table enemy mode, else None."""
    check_choice("enemy_mode", mode, ENEMY_MODES)
    tables = {ENEMY_LEARNED: ("enemy_table", enemy_table), ENEMY_LEARNER: ("robot_table",
                                                                           robot_table)}
    for other_mode, (name, table) in tables.items():
      if table is not None and mode != other_mode:
        raise ValueError(f"{name} is for enemy_mode={other_mode!r}, not {mode!r}")
    if mode not in TABLE_ENEMY_MODES:
      return None
    if task != "shoot_avoid":
      raise ValueError(f"enemy_mode={mode!r} plays shoot_avoid (the enemy blocks shots), "
                       f"not {task!r}; use a scripted enemy there")
    name, table = tables[mode]
    if table is None:
      raise ValueError(f"enemy_mode={mode!r} needs {name}, a (3770, 9) Q-table over S^c")
    if np.shape(table) != (state_spaces.N_STATES_C, paper.NUM_ACTIONS):
      raise ValueError(f"{name} has shape {np.shape(table)}, expected "
                       f"({state_spaces.N_STATES_C}, {paper.NUM_ACTIONS}) (S^c)")
    return opponent.HeldTablePolicy(table, num_envs, max_hold_steps)

  def reseed(self, seed) -> None:
    """Restarts the generator of unseeded trials as a new env of ``seed`` has it
    (the rest of a trial's draws are its own)."""
    self._rng = np.random.default_rng(seed)

  # --- Trials -------------------------------------------------------------------

  def start_trials(self, ids, starts) -> None:
    ids = np.asarray(ids, np.int64)
    poses = {name: np.zeros((ids.size, 3)) for name in self.physics.objects}
    sides = np.zeros(ids.size, np.int64)
    keys = np.zeros(ids.size, np.int64)
    for row, start in enumerate(starts):
      rng = self._rng if start.seed is None else np.random.default_rng(start.seed)
      if start.poses is not None:
        drawn = _given_poses(start.poses, self.physics.objects)
      else:
        drawn = placement.random_placement(
            rng, with_ball=self._kind.with_ball, with_enemy=self._kind.with_enemy,
            mission_distance=start.mission_distance if self._kind.with_ball else None)
        drawn = enemy_lib.start_poses(self.enemy_mode, drawn)
      for name, pose in drawn.items():
        poses[name][row] = pose
      sides[row] = rng.integers(2)  # The robot's "lost" memory starts on a random side.
      keys[row] = trial_draws.draw_key(rng)
    self.physics.place(ids, poses, keys)
    self._perception.reset(ids, sides)
    if self._player is not None:
      self._enemy_perception.reset(ids, 1 - sides)
      self._player.reset(ids, keys)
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
    if self._feature_vectors is not None:
      self._feature_vectors[scenes] = feature_lib.feature_vectors(features)
    if self._player is not None:  # The enemy's camera sees the robot as its enemy.
      cam_xpos, cam_xmat = self.physics.enemy_camera_poses()
      robot = frames["robot"]
      features = projected.features_from_poses(
          self._projector, cam_xpos[scenes], cam_xmat[scenes], ball_xpos=ball[0][scenes],
          enemy_xpos=robot[0][scenes], enemy_xmat=robot[1][scenes])
      self._enemy_view[scenes] = self._enemy_perception(features, ids).state_c

  def observe(self) -> dict[str, np.ndarray]:
    """The learner's states: the robot's, or with enemy_mode "learner" the
    enemy's view as "c"."""
    if self.enemy_mode == ENEMY_LEARNER:
      return {"c": self._enemy_view.copy()}
    return {space: values.copy() for space, values in self._states.items()}

  def feature_vectors(self) -> np.ndarray:
    """(N, 23) the robot camera's features of every simulation, scaled
    (`mjsoccer.perception.features.feature_vectors`): what the states are
    quantised from; needs ``with_features``."""
    if self._feature_vectors is None:
      raise ValueError("this BatchedVectorEnv keeps no features: make it with "
                       "with_features=True")
    return self._feature_vectors.copy()

  def enemy_view(self) -> np.ndarray:
    """The enemy's S^c of every simulation (table enemy modes only)."""
    if self._player is None:
      raise ValueError(f"enemy_mode={self.enemy_mode!r} does not project the enemy's view")
    return self._enemy_view.copy()

  def step(self, actions, running) -> VectorStep:
    # Only the running simulations advance: a finished test trial costs nothing.
    running = np.asarray(running, bool)
    actions = np.asarray(actions, np.int64)
    if self.enemy_mode == ENEMY_LEARNED:
      enemy = self._player.act(self._enemy_view, running)
      events = self.physics.step(actions, enemy_motors=paper.MOTOR_SIGNS[enemy],
                                 active=running)
    elif self.enemy_mode == ENEMY_LEARNER:
      robot = self._player.act(self._states["c"], running)
      events = self.physics.step(robot, enemy_motors=paper.MOTOR_SIGNS[actions],
                                 active=running)
    else:
      events = self.physics.step(actions, active=running)
    # A scene that did not move would be perceived the same again (perception
    # is idempotent on one image), so only the running ones are projected.
    self._perceive(None if running.all() else np.flatnonzero(running))
    return VectorStep(self.observe(), events.goal, events.collision, fault=events.fault)

  # --- Checkpoints ----------------------------------------------------------------

  def checkpointable(self, waiting) -> bool:
    return True

  def get_state(self):
    arrays = {f"physics_{k}": v for k, v in self.physics.get_state().items()}
    memory = self._perception.memory
    arrays |= {f"perception_{k}": getattr(memory, k).copy() for k in memory.FIELDS}
    arrays |= {f"states_{k}": v.copy() for k, v in self._states.items()}
    values = {"rng": self._rng.bit_generator.state}
    if self._player is not None:
      memory = self._enemy_perception.memory
      arrays |= {f"enemy_perception_{k}": getattr(memory, k).copy() for k in memory.FIELDS}
      player_arrays, values["player"] = self._player.get_state()
      arrays |= {f"player_{k}": v for k, v in player_arrays.items()}
      arrays["enemy_view"] = self._enemy_view.copy()
    return arrays, values

  def set_state(self, arrays, values) -> None:
    self.physics.set_state({k[len("physics_"):]: np.asarray(v) for k, v in arrays.items()
                            if k.startswith("physics_")})
    memory = self._perception.memory
    for name in memory.FIELDS:
      getattr(memory, name)[:] = arrays[f"perception_{name}"]
    for space, states in self._states.items():
      states[:] = arrays[f"states_{space}"]
    self._rng.bit_generator.state = values["rng"]
    if self._player is not None:
      memory = self._enemy_perception.memory
      for name in memory.FIELDS:
        getattr(memory, name)[:] = arrays[f"enemy_perception_{name}"]
      self._player.set_state({k[len("player_"):]: v for k, v in arrays.items()
                              if k.startswith("player_")}, values["player"])
      self._enemy_view[:] = arrays["enemy_view"]

  def close(self) -> None:
    pass


def _given_poses(poses, objects) -> dict:
  """A `TrialStart`'s given poses, checked against the task's objects."""
  if set(poses) != set(objects):
    raise ValueError(f"a given start places {sorted(poses)}, but the task has "
                     f"{sorted(objects)}: give (x, y, yaw) for each of them")
  return {name: tuple(float(v) for v in poses[name]) for name in objects}
