"""Projected perception: features from geometry, and how well they agree
with the rendered pipeline's."""

import math

import cv2
import numpy as np
import pytest

from mjsoccer import perception
from mjsoccer.perception import states
from mjsoccer.perception.column_blobs import BlobMeasure
from mjsoccer.perception.features import FeatureBatch
from mjsoccer.perception.quantise import quantise_scene
from mjsoccer.perception.quantise import remember
from mjsoccer.perception.segmentation import Masks
from mjsoccer.studies import agreement
from mjsoccer.tasks import projected
from mjsoccer.tasks import soccer

WIDTH, HEIGHT = 80, 60
CAMERA_HEIGHT = 0.08
MIN_AGREEMENT = 0.97
AGREEMENT_SCENES = 2000
AGREEMENT_STEPS = 600


@pytest.fixture(scope="module")
def projector():
  physics = soccer.make_physics(soccer.TASK_KINDS["shoot_avoid"])
  return projected.make_projector(physics, WIDTH, HEIGHT)


def _camera(x, y, yaw):
  """A level camera at (x, y) looking along ``yaw``: (1, 3) pos, (1, 3, 3)."""
  forward = np.array([math.cos(yaw), math.sin(yaw), 0.0])
  up = np.array([0.0, 0.0, 1.0])
  right = np.cross(forward, up)
  return (np.array([[x, y, CAMERA_HEIGHT]]),
          np.stack([right, up, -forward], axis=1)[None])


def _enemy(x, y, yaw=0.0):
  c, s = math.cos(yaw), math.sin(yaw)
  return np.array([[x, y, 0.0]]), np.array([[[c, -s, 0], [s, c, 0], [0, 0, 1]]])


def _features(projector, camera, ball=None, enemy=None):
  enemy_pos, enemy_mat = (None, None) if enemy is None else enemy
  return projector(*camera, None if ball is None else np.array([ball], float),
                   enemy_pos, enemy_mat)


# ---------------------------------------------------------- hand-placed --

@pytest.mark.parametrize("distance", [0.3, 0.6, 1.2])
def test_ball_dead_ahead_is_centred_with_its_angular_diameter(projector,
                                                              distance):
  camera = _camera(-0.5, 0.0, 0.0)
  ball = _features(projector, camera,
                   ball=(-0.5 + distance, 0.0, CAMERA_HEIGHT)).ball
  focal = (WIDTH / 2) / math.tan(math.radians(15))
  diameter = 2 * focal * math.tan(math.asin(0.03 / distance))
  x0, y0, x1, y1 = ball.bbox[0]
  assert ball.visible[0]
  assert ball.centroid_x[0] == pytest.approx(WIDTH / 2, abs=0.01)
  assert x0 + x1 == WIDTH  # Symmetric about the centre.
  assert abs((x1 - x0) - diameter) <= 1.0
  assert abs((y1 - y0) - diameter) <= 1.0
  assert ball.area[0] == pytest.approx(math.pi * diameter**2 / 4, rel=0.15)


@pytest.mark.parametrize("where", ["behind the camera", "beyond the left border",
                                   "beyond the right border"])
def test_objects_outside_the_view_are_not_visible(projector, where):
  camera = _camera(0.0, -0.5, math.pi / 2)
  # Ball (3 degrees wide at 0.6 m) 19 degrees off, enemy (about 16 degrees
  # wide at 0.7 m) 30 degrees off: both just past the 15-degree half-view.
  bearing = {"behind the camera": math.pi, "beyond the left border":
             math.radians(19), "beyond the right border": math.radians(-19)}[where]
  direction = (math.cos(math.pi / 2 + bearing), math.sin(math.pi / 2 + bearing))
  ball = (0.6 * direction[0], -0.5 + 0.6 * direction[1], 0.03)
  enemy_bearing = bearing if bearing == math.pi else bearing * 30 / 19
  enemy = _enemy(0.7 * math.cos(math.pi / 2 + enemy_bearing),
                 -0.5 + 0.7 * math.sin(math.pi / 2 + enemy_bearing))
  batch = _features(projector, camera, ball=ball, enemy=enemy)
  assert not batch.ball.visible[0] and not batch.enemy.visible[0]
  # Just inside the border it is seen, cut by it.
  inside = math.copysign(math.radians(14), bearing) if bearing < math.pi else 0
  direction = (math.cos(math.pi / 2 + inside), math.sin(math.pi / 2 + inside))
  seen = _features(projector, camera,
                   ball=(0.6 * direction[0], -0.5 + 0.6 * direction[1], 0.03)).ball
  assert seen.visible[0]
  if bearing < math.pi:
    border = 0 if bearing > 0 else WIDTH
    assert border in (seen.bbox[0][0], seen.bbox[0][2])


def test_enemy_in_front_hides_the_ball_and_the_ball_reads_occluded(projector):
  camera = _camera(0.0, -0.6, math.pi / 2)
  perceive = perception.BatchPerception(n_scenes=1)
  perceive.reset(initial_sides=states.SIDE_LEFT)
  seen = _features(projector, camera, ball=(0.0, 0.2, 0.03),
                   enemy=_enemy(-0.7, 0.3))
  first = perceive(seen)
  assert seen.ball.visible[0] and not seen.enemy.visible[0]
  assert states.ball_label(first.ball_code[0]) == "ball:center/small"
  # Straight behind the enemy's mast: the ball's top does not show over it.
  hidden = _features(projector, camera, ball=(0.0, 0.2, 0.03),
                     enemy=_enemy(0.0, -0.25, math.pi / 2))
  assert not hidden.ball.visible[0] and hidden.enemy.visible[0]
  second = perceive(hidden)
  assert second.ball_code[0] == states.BALL_OCCLUDED
  assert states.is_occluded_substate(second.state_c[0])
  # The ball in front of the enemy hides part of it instead.
  front = _features(projector, camera, ball=(0.0, -0.3, 0.03),
                    enemy=_enemy(0.0, 0.3))
  assert front.ball.visible[0] and front.enemy.visible[0]
  alone = _features(projector, camera, enemy=_enemy(0.0, 0.3))
  assert front.enemy.area[0] < alone.enemy.area[0]


@pytest.mark.parametrize("x, orientation", [(-0.6, "left"), (0.0, "front"),
                                            (0.6, "right")])
def test_goal_seen_from_its_side_reads_that_orientation(projector, x,
                                                        orientation):
  y = 0.3
  camera = _camera(x, y, math.atan2(1.15 - y, -x))
  batch = _features(projector, camera)
  assert batch.goal.visible[0]
  percept = perception.BatchPerception(n_scenes=1)(batch)
  label = states.goal_label(percept.goal_code[0])
  assert label.startswith("goal:center/") and label.endswith(f"/{orientation}")


def test_enemy_mast_in_front_of_the_goal_splits_it_into_two_blobs(projector):
  camera = _camera(0.0, -0.3, math.pi / 2)
  whole = _features(projector, camera).goal
  split = _features(projector, camera, enemy=_enemy(0.0, 0.0, math.pi / 2))
  # The mast hides the goal's middle columns (the shell stays below the
  # goal): the goal is the larger of the pieces beside it.
  (x0, _, x1, _), (whole_x0, _, whole_x1, _) = split.goal.bbox[0], whole.bbox[0]
  assert split.enemy.visible[0] and split.goal.visible[0]
  assert whole_x0 <= x0 < x1 <= whole_x1 and (x0, x1) != (whole_x0, whole_x1)
  assert x0 == whole_x0 or x1 == whole_x1
  assert split.goal.area[0] < 0.6 * whole.area[0]


def test_batch_of_scenes_equals_the_scenes_one_by_one(projector):
  rng = np.random.default_rng(3)
  poses = [agreement.scene_poses(rng, kind) for kind in agreement.SCENE_KINDS * 8]
  physics = soccer.make_physics(soccer.TASK_KINDS["shoot_avoid"])
  ids = projected.pose_ids(physics)
  arrays = {key: [] for key in ("cam_xpos", "cam_xmat", "ball_xpos",
                                "enemy_xpos", "enemy_xmat")}
  singles = []
  for scene in poses:
    for name, (x, y, yaw) in scene.items():
      physics.set_pose(name, x, y, yaw)
    singles.append(projected.features_of_physics(projector, physics, ids).scene(0))
    data = physics.data.ptr
    for key, value in (("cam_xpos", data.cam_xpos[ids.camera]),
                       ("cam_xmat", data.cam_xmat[ids.camera]),
                       ("ball_xpos", data.xpos[ids.ball]),
                       ("enemy_xpos", data.xpos[ids.enemy]),
                       ("enemy_xmat", data.xmat[ids.enemy])):
      arrays[key].append(value.copy())
  batch = projected.features_from_poses(
      projector, **{k: np.array(v) for k, v in arrays.items()})
  assert [batch.scene(i) for i in range(len(poses))] == singles


# --------------------------------------------------------- column blobs --

def _random_blob_image(rng, width=WIDTH, height=HEIGHT):
  """Masks of a few convex shapes that never share a column."""
  image = np.zeros((height, width), np.uint8)
  x = 0
  while x < width - 4:
    x += int(rng.integers(1, 8))
    w = int(rng.integers(1, 14))
    y0, y1 = sorted(rng.integers(0, height, 2))
    if rng.random() < 0.5:
      cv2.rectangle(image, (x, int(y0)), (min(x + w, width) - 1, int(y1)), 1, -1)
    else:
      radius = max(1, w // 2)
      cv2.circle(image, (x + radius, int(y0)), radius, 1, -1)
    x += w + 1
  return image.astype(bool)


def test_column_blobs_measure_what_features_measure_on_full_masks():
  rng = np.random.default_rng(0)
  measure = BlobMeasure(WIDTH, min_pixels=3)
  weights = np.left_shift(np.uint64(1), np.arange(HEIGHT, dtype=np.uint64))
  for _ in range(200):
    mask = _random_blob_image(rng)
    _, _, stats, _ = cv2.connectedComponentsWithStats(mask.view(np.uint8))
    areas = sorted(stats[1:, cv2.CC_STAT_AREA])
    if len(areas) > 1 and areas[-1] == areas[-2]:
      continue  # A tie: OpenCV takes the first in raster order, we don't.
    columns = (mask.astype(np.uint64) * weights[:, None]).sum(
        axis=0, dtype=np.uint64)[None]
    expected = perception.extract_features(
        Masks(ball=mask, goal=mask, enemy=np.zeros_like(mask)),
        3 / (WIDTH * HEIGHT))
    for found, wanted in ((measure(columns), expected.ball),
                          (measure(columns, goal=True), expected.goal)):
      assert bool(found.visible[0]) == wanted.visible
      if wanted.visible:
        assert tuple(found.bbox[0]) == wanted.bbox
        assert found.area[0] == wanted.area
        assert found.centroid_x[0] == pytest.approx(wanted.centroid_x)
    if expected.goal.visible:
      assert (found.left_edge_height[0], found.right_edge_height[0]) == (
          expected.goal.left_edge_height, expected.goal.right_edge_height)


# ------------------------------------------------------------ quantiser --

def _random_scene(rng):
  def obj(goal=False):
    if rng.random() < 0.3:
      return perception.features.GOAL_NOT_VISIBLE if goal else (
          perception.features.NOT_VISIBLE)
    x0, x1 = sorted(rng.integers(0, WIDTH, 2))
    y0, y1 = sorted(rng.integers(0, HEIGHT, 2))
    box = (int(x0), int(y0), int(x1) + 1, int(y1) + 1)
    fields = dict(visible=True, centroid_x=float(rng.uniform(x0, x1 + 1)),
                  centroid_y=math.nan, area=int(rng.integers(3, 300)), bbox=box)
    if not goal:
      return perception.ObjectFeatures(**fields)
    return perception.GoalFeatures(**fields,
                                   left_edge_height=int(rng.integers(1, 30)),
                                   right_edge_height=int(rng.integers(1, 30)))
  return perception.SceneFeatures(ball=obj(), goal=obj(goal=True), enemy=obj(),
                                  width=WIDTH, height=HEIGHT)


def test_vectorised_quantiser_gives_the_scalar_codes_scene_by_scene():
  rng = np.random.default_rng(1)
  n_scenes, n_steps = 12, 40
  config = perception.PerceptionConfig()
  sides = rng.integers(2, size=n_scenes)
  batch = perception.BatchPerception(config, n_scenes=n_scenes)
  batch.reset(initial_sides=sides)
  memories = [perception.SceneMemory(int(side), int(side), int(side), None)
              for side in sides]
  for step in range(n_steps):
    scenes = [_random_scene(rng) for _ in range(n_scenes)]
    if step == n_steps // 2:  # Some trials restart mid-way.
      batch.reset(np.array([1, 5]), initial_sides=np.array([1, 0]))
      memories[1] = perception.SceneMemory(1, 1, 1, None)
      memories[5] = perception.SceneMemory(0, 0, 0, None)
    percept = batch(FeatureBatch.from_scenes(scenes))
    for i, scene in enumerate(scenes):
      codes = quantise_scene(scene, memories[i], config.quantiser,
                             config.horizontal_fov_deg)
      memories[i] = remember(memories[i], scene)
      assert (percept.ball_code[i], percept.goal_code[i],
              percept.enemy_code[i]) == (codes.ball, codes.goal, codes.enemy)
      assert percept.state_g[i] == states.encode_g(codes.ball_g, codes.goal)
      assert percept.state_c[i] == states.encode_c(codes.ball, codes.goal,
                                                   codes.enemy)
      assert percept.state_r[i] == codes.enemy


def test_batch_reset_rejects_a_side_that_is_not_one():
  with pytest.raises(ValueError, match="SIDE_LEFT"):
    perception.BatchPerception(n_scenes=3).reset(initial_sides=[0, 2, 1])


# ------------------------------------------------------------ agreement --

@pytest.mark.slow
def test_projected_states_agree_with_rendered_ones():
  scenes = agreement.measure_scenes(AGREEMENT_SCENES, seed=1)
  trajectories = agreement.measure_trajectories(AGREEMENT_STEPS, seed=1,
                                                designs=("clock", "clock_near"))
  assert {"g@clock", "c@clock", "g@clock_near", "c@clock_near"} <= set(trajectories.rates())
  for tally in (scenes, trajectories):
    rates = tally.rates()
    assert min(rates.values()) >= MIN_AGREEMENT, (rates,
                                                  tally.confusion.most_common(5))
