"""The soccer tasks: shoot, avoid, and shoot while avoiding (sections 4-5).

Actions are `mjsoccer.paper`'s nine (left, right) motor pairs, as a
``DiscreteArray(9)``. One control step is 1/30 s, the paper's video rate: the
model's physics steps in 1/30 s (`substeps_for`: five of field.xml's 1/150 s),
then one render of the robot camera.

The states come from the rendered image (``state_source="rendered"``, the
default) or, without rendering, from the camera's and the objects' poses
projected through the same camera model (``"projected"``, see
`mjsoccer.tasks.projected`); a projected environment has no ``pixels``.

Observations (only what the camera shows, plus the events of the step):

=============  ==================  =======================================
key            spec                meaning
=============  ==================  =======================================
pixels         uint8 (H, W, 3)     the robot camera's RGB image (rendered only)
state_g        DiscreteArray(319)  shooting state S^g (shoot, shoot_avoid)
state_r        DiscreteArray(11)   enemy state S^r (avoid, shoot_avoid)
state_c        DiscreteArray(3770) combined state S^c (shoot_avoid)
goal_scored    DiscreteArray(2)    1 if the ball entered the goal this step
collision      DiscreteArray(2)    1 if robot and enemy touched this step
=============  ==================  =======================================

Rewards follow the paper: 3 for a goal (section 5.1) and -1 for a collision
(section 5.2). The timestep's reward is their sum over the events present in
the task; `goal_scored` and `collision` expose both events, so each learner
takes its own reward (Q^g: 3 x goal_scored; Q^r: -1 x collision).

A trial ends with success (discount 0) when the ball enters the goal, and
otherwise at `time_limit_steps` control steps (default 1000, 33 s: enough to
cross the 2 m field several times at 0.3 m/s; discount 1, a truncation).
"""

from __future__ import annotations

import collections
import dataclasses

import numpy as np
from dm_control.rl import control
from dm_control.suite import base
from dm_env import specs

from mjsoccer import paper
from mjsoccer import perception
from mjsoccer import trial_draws
from mjsoccer.checks import check_choice
from mjsoccer.paper import CONTROL_TIMESTEP
from mjsoccer.perception import projection
from mjsoccer.perception import states
from mjsoccer.perception.pipeline import DEFAULT_HORIZONTAL_FOV_DEG
from mjsoccer.perception.pipeline import DEFAULT_IMAGE_HEIGHT
from mjsoccer.perception.pipeline import DEFAULT_IMAGE_WIDTH
from mjsoccer.tasks import enemy as enemy_lib
from mjsoccer.tasks import model as names
from mjsoccer.tasks import placement
from mjsoccer.tasks import projected
from mjsoccer.tasks.physics import SoccerPhysics

DEFAULT_TIME_LIMIT_STEPS = 1000
MIN_IMAGE_SIZE = 16
MAX_IMAGE_SIZE = 640  # field.xml's off-screen buffer.
STATE_SOURCES = ("rendered", "projected")


@dataclasses.dataclass(frozen=True)
class TaskOptions:
  """Options of every task; pass them as keywords to `mjsoccer.tasks.load`."""
  image_width: int = DEFAULT_IMAGE_WIDTH
  """Robot camera image width in pixels (the horizontal view spans it)."""
  image_height: int = DEFAULT_IMAGE_HEIGHT
  """Robot camera image height in pixels."""
  camera_fov_deg: float = DEFAULT_HORIZONTAL_FOV_DEG
  """The robot camera's horizontal visual angle (degrees): the paper's 30 by
  default; a wide-angle webcam's 60 or 90 shows the ball longer on an orbit.
  Perception reads it (a `perception` config must agree)."""
  time_limit_steps: int = DEFAULT_TIME_LIMIT_STEPS
  """A trial without a goal ends after this many control steps."""
  enemy_mode: str = "paper"
  """How the enemy moves: "paper" (section 5.2), "static" or "goalkeeper"."""
  mission_distance: float | None = None
  """Easy missions ([8]): the ball starts within this distance (m) of the goal,
  the robot just behind it. None places everything at random on the field."""
  perception: perception.PerceptionConfig | None = None
  """Segmentation thresholds and quantiser settings; None for the defaults."""
  state_source: str = "rendered"
  """Where states come from: "rendered" (the camera image, segmented) or
  "projected" (poses projected through the camera model, no image; its
  image height is at most 64)."""

  def __post_init__(self):
    for field in ("image_width", "image_height"):
      value = getattr(self, field)
      if not isinstance(value, (int, np.integer)) or not (
          MIN_IMAGE_SIZE <= value <= MAX_IMAGE_SIZE):
        raise ValueError(f"{field}={value!r} is invalid; use an integer in "
                         f"[{MIN_IMAGE_SIZE}, {MAX_IMAGE_SIZE}]")
    if not isinstance(self.time_limit_steps, (int, np.integer)) or self.time_limit_steps < 1:
      raise ValueError(f"time_limit_steps={self.time_limit_steps!r} is invalid; "
                       "use a positive integer")
    check_choice("enemy_mode", self.enemy_mode, enemy_lib.ENEMY_MODES)
    if self.mission_distance is not None and not self.mission_distance > 0:
      raise ValueError(f"mission_distance={self.mission_distance!r} is invalid; "
                       "use a positive distance in metres or None")
    if self.state_source not in STATE_SOURCES:
      raise ValueError(f"unknown state_source {self.state_source!r}; choose one "
                       f"of: {', '.join(STATE_SOURCES)}")
    if (self.state_source == "projected"
        and self.image_height > projection.MAX_ROWS):
      raise ValueError(f"image_height={self.image_height} is too tall for "
                       f"state_source='projected'; use at most "
                       f"{projection.MAX_ROWS} rows")
    if self.perception is not None and not isinstance(
        self.perception, perception.PerceptionConfig):
      raise ValueError("perception must be a PerceptionConfig or None; got "
                       f"{type(self.perception).__name__}")
    if not 0 < self.camera_fov_deg < 180:
      raise ValueError(f"camera_fov_deg={self.camera_fov_deg!r} is invalid; use an angle "
                       "in (0, 180) degrees (the paper's camera: 30)")
    self.perception_config()  # Refuses a perception config of another angle.

  def perception_config(self) -> "perception.PerceptionConfig":
    """The perception settings, with the camera's angle."""
    return perception.pipeline.for_camera(self.perception, self.camera_fov_deg)


@dataclasses.dataclass(frozen=True)
class TaskKind:
  with_ball: bool
  with_enemy: bool


TASK_KINDS = {
    "shoot": TaskKind(with_ball=True, with_enemy=False),
    "avoid": TaskKind(with_ball=False, with_enemy=True),
    "shoot_avoid": TaskKind(with_ball=True, with_enemy=True),
}


class SoccerTask(base.Task):
  """One of the soccer tasks; the kind decides which objects exist."""

  def __init__(self, kind: TaskKind, options: TaskOptions, seed=None):
    super().__init__(random=None)
    self._kind = kind
    self._options = options
    self._rng = np.random.default_rng(seed)
    config = options.perception_config()
    self._projected = options.state_source == "projected"
    if self._projected:
      self._perceive = perception.BatchPerception(config, n_scenes=1)
    else:
      self._perceive = perception.Perception(config)
    self._projector = None
    self._pose_ids = None
    self.initial_side = states.SIDE_LEFT
    """The side unseen objects were lost to at this episode's start."""
    self.trial_key = 0
    """The key of this episode's random events (`mjsoccer.trial_draws`)."""
    self._enemy = enemy_lib.make_enemy(options.enemy_mode)
    self.mission_distance = options.mission_distance
    self.next_placement: dict[str, tuple[float, float, float]] | None = None
    self._steps = 0
    self._goal = False
    self._collision = False
    self.last_percept = None

  @property
  def kind(self) -> TaskKind:
    return self._kind

  @property
  def options(self) -> TaskOptions:
    return self._options

  @property
  def rng(self) -> np.random.Generator:
    """The task's own generator: each trial's placement, initial lost side and
    the key of its random events (`mjsoccer.trial_draws`), in that order."""
    return self._rng

  def reseed(self, seed) -> None:
    """Restarts the task's generator, e.g. to replay one trial for every method."""
    self._rng = np.random.default_rng(seed)

  def initialize_episode(self, physics: SoccerPhysics):
    physics.configure_robot_camera(self._options.image_width, self._options.image_height,
                                   self._options.camera_fov_deg)
    poses = placement.random_placement(
        self._rng, with_ball=self._kind.with_ball, with_enemy=self._kind.with_enemy,
        mission_distance=self.mission_distance if self._kind.with_ball else None)
    poses = enemy_lib.start_poses(self._options.enemy_mode, poses)
    if self.next_placement is not None:  # A scripted start, used once.
      poses, self.next_placement = dict(self.next_placement), None
    for name, (x, y, yaw) in poses.items():
      physics.set_pose(name, x, y, yaw)
    for name in (names.ROBOT, names.ENEMY):
      if name in physics.objects:
        physics.set_motors(name, 0, 0)
    # The robot has seen nothing yet; its "lost" memory starts on a random side.
    initial_side = int(self._rng.integers(2))
    self.initial_side = initial_side
    # The trial's random events, keyed as the batched simulator keys them.
    self.trial_key = trial_draws.draw_key(self._rng)
    self._enemy.reset(self.trial_key)
    if self._projected:
      self._perceive.reset(initial_sides=initial_side)
      if self._projector is None:
        options = self._options
        self._projector = projected.make_projector(
            physics, options.image_width, options.image_height,
            self._perceive.config.thresholds.min_blob_fraction, options.camera_fov_deg)
        self._pose_ids = projected.pose_ids(physics)
    else:
      self._perceive.reset(initial_side=initial_side)
    self._steps = 0
    self._goal = False
    self._collision = False
    self.last_percept = None

  def action_spec(self, physics):
    return specs.DiscreteArray(paper.NUM_ACTIONS, dtype=np.int32, name="action")

  def before_step(self, action, physics: SoccerPhysics):
    action = np.asarray(action)
    if action.shape != () or not np.issubdtype(action.dtype, np.integer) or not (
        0 <= int(action) < paper.NUM_ACTIONS):
      raise ValueError(f"action {action.tolist()!r} is invalid; use an integer in "
                       f"[0, {paper.NUM_ACTIONS}) (see mjsoccer.paper)")
    left, right = paper.MOTOR_SIGNS[int(action)]
    physics.set_motors(names.ROBOT, left, right)
    if self._kind.with_enemy:
      scene = enemy_lib.Scene(
          enemy=physics.pose(names.ENEMY), robot=physics.pose(names.ROBOT),
          ball=physics.pose(names.BALL) if self._kind.with_ball else None)
      physics.set_motors(names.ENEMY, *self._enemy.motors(scene))

  def after_step(self, physics: SoccerPhysics):
    self._steps += 1
    self._goal = physics.ball_in_goal()
    self._collision = physics.contact_in_last_step

  def observation_spec(self, physics):
    spec = collections.OrderedDict()
    if not self._projected:
      spec["pixels"] = specs.Array(
          (self._options.image_height, self._options.image_width, 3), np.uint8,
          name="pixels")
    if self._kind.with_ball:
      spec["state_g"] = specs.DiscreteArray(states.N_STATES_G, dtype=np.int32, name="state_g")
    if self._kind.with_enemy:
      spec["state_r"] = specs.DiscreteArray(states.N_STATES_R, dtype=np.int32, name="state_r")
    if self._kind.with_ball and self._kind.with_enemy:
      spec["state_c"] = specs.DiscreteArray(states.N_STATES_C, dtype=np.int32, name="state_c")
    if self._kind.with_ball:
      spec["goal_scored"] = specs.DiscreteArray(2, dtype=np.int32, name="goal_scored")
    if self._kind.with_enemy:
      spec["collision"] = specs.DiscreteArray(2, dtype=np.int32, name="collision")
    return spec

  def _perceive_projected(self, physics: SoccerPhysics) -> perception.Percept:
    batch = projected.features_of_physics(self._projector, physics, self._pose_ids)
    return perception.pipeline.percept_of(self._perceive(batch), 0, batch.scene(0))

  def get_observation(self, physics: SoccerPhysics):
    obs = collections.OrderedDict()
    if self._projected:
      percept = self._perceive_projected(physics)
    else:
      pixels = physics.render_robot_camera()
      percept = self._perceive(pixels)
      obs["pixels"] = pixels
    self.last_percept = percept
    if self._kind.with_ball:
      obs["state_g"] = np.int32(percept.state_g)
    if self._kind.with_enemy:
      obs["state_r"] = np.int32(percept.state_r)
    if self._kind.with_ball and self._kind.with_enemy:
      obs["state_c"] = np.int32(percept.state_c)
    if self._kind.with_ball:
      obs["goal_scored"] = np.int32(self._goal)
    if self._kind.with_enemy:
      obs["collision"] = np.int32(self._collision)
    return obs

  def get_reward(self, physics):
    reward = 0.0
    if self._goal:
      reward += paper.REWARD_GOAL
    if self._collision:
      reward += paper.REWARD_COLLISION
    return reward

  def get_termination(self, physics):
    if self._goal:
      return 0.0
    if self._steps >= self._options.time_limit_steps:
      return 1.0
    return None


def substeps_for(timestep: float) -> int:
  """Physics steps in one control step for a model of this ``timestep`` (s)."""
  substeps = round(CONTROL_TIMESTEP / timestep)
  if substeps < 1 or not np.isclose(substeps * timestep, CONTROL_TIMESTEP):
    raise ValueError(f"a model timestep of {timestep} s does not divide the 1/30 s "
                     "control step; set field.xml's <option timestep> to 1/30 s "
                     "divided by a whole number")
  return substeps


def make_physics(kind: TaskKind, models: str | None = None) -> SoccerPhysics:
  """The physics of a task kind's scene, from the package's models or the
  folder ``models`` (another field.xml and robot.xml)."""
  xml = names.scene_xml(with_ball=kind.with_ball, with_enemy=kind.with_enemy, models=models)
  return SoccerPhysics.from_xml_string(xml)


def load(name: str, *, seed=None, **options) -> control.Environment:
  """A dm_control environment for task `name` ("shoot", "avoid" or "shoot_avoid").

  `seed` seeds the task's own generator (placements, the enemy, the robot's
  initial "lost" side); the same seed gives the same trajectories. Keyword
  options are the fields of `TaskOptions`.
  """
  check_choice("task", name, TASK_KINDS)
  valid = {field.name for field in dataclasses.fields(TaskOptions)}
  unknown = sorted(set(options) - valid)
  if unknown:
    raise ValueError(f"unknown option(s) {', '.join(map(repr, unknown))} for task "
                     f"{name!r}; valid options: {', '.join(sorted(valid))}")
  kind = TASK_KINDS[name]
  task = SoccerTask(kind, TaskOptions(**options), seed=seed)
  return environment(make_physics(kind), task)


def environment(physics: SoccerPhysics, task: base.Task) -> control.Environment:
  """``task`` on ``physics``, a control step of `substeps_for` the model's
  timestep: the substeps the batched simulator takes too (`mjsoccer.tasks.batched`)."""
  # The task ends trials itself after time_limit_steps (exact step counts).
  # legacy_step=False: one mj_step call for all substeps, no extra forward pass.
  return control.Environment(physics, task, n_sub_steps=substeps_for(physics.model.opt.timestep),
                             legacy_step=False)
