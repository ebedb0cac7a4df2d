"""The robot's perception: camera image in, S^g / S^r / S^c states out.

Pure numpy and OpenCV, so the real robot uses it unchanged::

  perception = Perception()
  perception.reset(initial_side=states.SIDE_LEFT)  # at each episode start
  percept = perception(image_rgb)  # HxWx3 uint8
  percept.state_c, percept.label("c")

`BatchPerception` quantises a `FeatureBatch` of N scenes at once (e.g. from
`projection`, without images); `Perception` is it for a batch of one image.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from mjsoccer.perception import percept_kernels
from mjsoccer.perception import states
from mjsoccer.perception.features import FeatureBatch
from mjsoccer.perception.features import SceneFeatures
from mjsoccer.perception.features import extract_features
from mjsoccer.perception.quantise import ObjectMemory
from mjsoccer.perception.quantise import QuantiserConfig
from mjsoccer.perception.quantise import SceneMemory
from mjsoccer.perception.quantise import check_side
from mjsoccer.perception.quantise import quantise_batch
from mjsoccer.perception.quantise import quantise_scene
from mjsoccer.perception.quantise import remember
from mjsoccer.perception.segmentation import Masks
from mjsoccer.perception.segmentation import segment
from mjsoccer.perception.thresholds import DEFAULT_THRESHOLDS
from mjsoccer.perception.thresholds import ColourThresholds

# The robot camera's defaults, one home for the simulator, the real robot and
# every command: the paper's angle, and an image of 80 x 60 pixels (the render
# costs about the same at 160 x 120, the trial loop does not; docs/design.md).
DEFAULT_HORIZONTAL_FOV_DEG = 30.0  # Section 7.1: "its visual angle is 30".
DEFAULT_IMAGE_WIDTH = 80  # Pixels.
DEFAULT_IMAGE_HEIGHT = 60


@dataclasses.dataclass(frozen=True, slots=True)
class PerceptionConfig:
  """Everything perception needs to know about colours and the camera."""

  thresholds: ColourThresholds = DEFAULT_THRESHOLDS
  """Colour segmentation thresholds."""
  quantiser: QuantiserConfig = QuantiserConfig()
  """Size, orientation and occlusion thresholds (angles)."""
  horizontal_fov_deg: float = DEFAULT_HORIZONTAL_FOV_DEG
  """The camera's horizontal visual angle; turns pixels into degrees."""

  def __post_init__(self):
    if not isinstance(self.thresholds, ColourThresholds):
      raise ValueError("thresholds must be ColourThresholds; "
                       f"got {type(self.thresholds).__name__}")
    if not isinstance(self.quantiser, QuantiserConfig):
      raise ValueError("quantiser must be a QuantiserConfig; "
                       f"got {type(self.quantiser).__name__}")
    fov = self.horizontal_fov_deg
    if (isinstance(fov, bool) or not isinstance(fov, (int, float))
        or not math.isfinite(fov) or not 0.0 < fov < 180.0):
      raise ValueError(f"horizontal_fov_deg = {fov!r} is out of range; "
                       "expected 0 < horizontal_fov_deg < 180 (the paper's "
                       "camera: 30)")


@dataclasses.dataclass(frozen=True, slots=True)
class Percept:
  """What the robot perceives in one image."""

  masks: Masks | None
  """The colour masks; None where the states came from projection."""
  features: SceneFeatures
  ball_code: int
  """0-8 visible, 9 lost-left, 10 lost-right, 11 occluded (see `states`)."""
  goal_code: int
  enemy_code: int
  state_g: int
  """S^g index (an occluded ball counts as lost to its last side)."""
  state_r: int
  """S^r index: the enemy code."""
  state_c: int
  """S^c index, with the occluded substates."""

  def label(self, space: str = "c") -> str:
    """Readable state of space ``"g"``, ``"r"`` or ``"c"``."""
    index = {"g": self.state_g, "r": self.state_r, "c": self.state_c}.get(space)
    if index is None:
      raise ValueError(f"unknown state space {space!r}; choose one of: g, r, c")
    return states.state_label(space, index)


@dataclasses.dataclass(frozen=True, slots=True)
class BatchPercept:
  """What the robot perceives in each of N scenes: (N,) int arrays."""

  ball_code: np.ndarray
  goal_code: np.ndarray
  enemy_code: np.ndarray
  state_g: np.ndarray
  state_r: np.ndarray
  state_c: np.ndarray


def for_camera(config: PerceptionConfig | None,
               camera_fov_deg: float | None) -> PerceptionConfig:
  """``config`` (default settings if None) for a camera of horizontal angle
  ``camera_fov_deg`` (None: the config's own); refuses a config of another angle."""
  if config is None:
    return PerceptionConfig() if camera_fov_deg is None else PerceptionConfig(
        horizontal_fov_deg=camera_fov_deg)
  if camera_fov_deg is not None and config.horizontal_fov_deg != camera_fov_deg:
    raise ValueError(f"the perception config's horizontal_fov_deg="
                     f"{config.horizontal_fov_deg} differs from camera_fov_deg="
                     f"{camera_fov_deg}; give the perception config the camera's angle")
  return config


class BatchPerception:
  """Quantises `FeatureBatch`es of N scenes, remembering where objects went.

  ``reset(ids, initial_sides)`` at the start of each scene's episode; each
  call quantises one batch (scene ``i`` of every batch is scene ``i`` of the
  memory) and then records its visible objects. Calling it twice on one
  batch gives the same percept. ``compiled``: in `percept_kernels` (the same
  codes; None: where numba is installed).
  """

  def __init__(self, config: PerceptionConfig | None = None,
               n_scenes: int = 1, compiled: bool | None = None):
    self._config = PerceptionConfig() if config is None else config
    self._memory = ObjectMemory(n_scenes)
    self._use_kernel = percept_kernels.AVAILABLE if compiled is None else bool(compiled)

  @property
  def config(self) -> PerceptionConfig:
    return self._config

  @property
  def memory(self) -> ObjectMemory:
    """The live memory (arrays, one entry a scene)."""
    return self._memory

  def __len__(self) -> int:
    return len(self._memory)

  def reset(self, ids=slice(None), initial_sides=states.SIDE_LEFT) -> None:
    """Forgets all sightings of scenes ``ids`` (indices, a bool mask or a
    slice; default all); their unseen objects are lost to ``initial_sides``
    (one side, or one a scene in ``ids``)."""
    self._memory.reset(ids, initial_sides)

  def __call__(self, batch: FeatureBatch, ids=None) -> BatchPercept:
    """The percept of ``batch``: scene i of the batch is scene i of the
    memory, or, with ``ids`` (an index array), scene ``ids[i]``; the other
    scenes' memory is left as it is."""
    config = self._config
    if self._use_kernel:
      return self._compiled(batch, ids)
    memory = self._memory if ids is None else self._memory.take(ids)
    codes = quantise_batch(batch, memory, config.quantiser,
                           config.horizontal_fov_deg)
    memory.update(batch)
    if ids is not None:
      self._memory.put(ids, memory)
    return BatchPercept(
        ball_code=codes.ball, goal_code=codes.goal, enemy_code=codes.enemy,
        state_g=states.encode_g_batch(codes.ball_g, codes.goal),
        state_r=codes.enemy,
        state_c=states.encode_c_batch(codes.ball, codes.goal, codes.enemy))


  def _compiled(self, batch: FeatureBatch, ids) -> BatchPercept:
    """`__call__` in one compiled call (`percept_kernels.perceive`)."""
    config, quantiser, memory = self._config, self._config.quantiser, self._memory
    ids = (np.arange(len(memory)) if ids is None else np.asarray(ids, np.int64))
    deg_per_pixel = config.horizontal_fov_deg / batch.width
    ball, goal, enemy = batch.ball, batch.goal, batch.enemy
    codes = percept_kernels.perceive(
        ids, ball.visible, ball.centroid_x, ball.bbox, goal.visible, goal.centroid_x,
        goal.left_edge_height, goal.right_edge_height, enemy.visible, enemy.centroid_x,
        enemy.bbox, memory.ball_side, memory.goal_side, memory.enemy_side,
        memory.last_ball_bbox, memory.ball_seen, batch.width, deg_per_pixel,
        quantiser.ball_small_below_deg, quantiser.ball_large_from_deg,
        quantiser.goal_small_below_deg, quantiser.goal_large_from_deg,
        quantiser.enemy_small_below_deg, quantiser.enemy_large_from_deg,
        quantiser.goal_orientation_tolerance, quantiser.occlusion_margin_deg / deg_per_pixel,
        states.N_BALL_VISIBLE, states.N_GOAL_VISIBLE, states.N_ENEMY_VISIBLE,
        states.BALL_OCCLUDED, len(states.SIZES), len(states.ORIENTATIONS), states.G_TABLE,
        states.C_TABLE)
    return BatchPercept(*codes)


def percept_of(batch: BatchPercept, index: int, features: SceneFeatures,
               masks: Masks | None = None) -> Percept:
  """Scene ``index`` of ``batch`` as a `Percept` (ints)."""
  return Percept(
      masks=masks, features=features,
      ball_code=int(batch.ball_code[index]),
      goal_code=int(batch.goal_code[index]),
      enemy_code=int(batch.enemy_code[index]),
      state_g=int(batch.state_g[index]), state_r=int(batch.state_r[index]),
      state_c=int(batch.state_c[index]))


class Perception:
  """Segments, measures and quantises images, remembering where objects went.

  Call `reset` at each episode start. Calling it twice on one image gives the
  same percept: memory only changes for objects visible in the image, and
  their codes do not depend on it. The quantiser is `quantise_scene`, the
  one-scene twin of `BatchPerception`'s.
  """

  def __init__(self, config: PerceptionConfig | None = None):
    self._config = PerceptionConfig() if config is None else config
    self.reset()

  @property
  def config(self) -> PerceptionConfig:
    return self._config

  @property
  def memory(self) -> SceneMemory:
    """The memory (immutable): the side each object was last seen on."""
    return self._memory

  def reset(self, initial_side: int = states.SIDE_LEFT) -> None:
    """Forgets all sightings; unseen objects are lost to ``initial_side``."""
    side = check_side(initial_side)
    self._memory = SceneMemory(side, side, side, None)

  def __call__(self, image_rgb: np.ndarray) -> Percept:
    config = self._config
    masks = segment(image_rgb, config.thresholds)
    for mask in (masks.ball, masks.goal, masks.enemy):
      mask.flags.writeable = False  # A percept is a record; keep it one.
    scene = extract_features(masks, config.thresholds.min_blob_fraction)
    codes = quantise_scene(scene, self._memory, config.quantiser,
                           config.horizontal_fov_deg)
    self._memory = remember(self._memory, scene)
    return Percept(
        masks=masks, features=scene, ball_code=codes.ball, goal_code=codes.goal,
        enemy_code=codes.enemy, state_g=states.encode_g(codes.ball_g, codes.goal),
        state_r=codes.enemy,
        state_c=states.encode_c(codes.ball, codes.goal, codes.enemy))
