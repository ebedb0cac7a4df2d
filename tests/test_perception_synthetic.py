"""Perception on synthetic images drawn with OpenCV in the simulator's colours.

Scenes are laid out in reference pixels of a 160x120 image and scaled to the
image drawn, so one scene can be drawn at several resolutions. The camera is
level, so the horizon is the middle row: wall above, floor below.
"""

import ast
import json
import math
import os
import pathlib

import cv2
import numpy as np
import pytest

from mjsoccer import perception
from mjsoccer.bench.perception import time_perception
from mjsoccer.perception import DEFAULT_THRESHOLDS
from mjsoccer.perception import ColourThresholds
from mjsoccer.perception import HSVRange
from mjsoccer.perception import Perception
from mjsoccer.perception import PerceptionConfig
from mjsoccer.perception import QuantiserConfig
from mjsoccer.perception import extract_features
from mjsoccer.perception import load_thresholds
from mjsoccer.perception import save_thresholds
from mjsoccer.perception import segment
from mjsoccer.perception import state_label
from mjsoccer.perception import states
from mjsoccer.perception.quantise import ENEMY_HEIGHT_M
from mjsoccer.perception.quantise import post_height_ratio
from mjsoccer.perception.quantise import sphere_angle_deg
from mjsoccer.perception.quantise import upright_angle_deg
from mjsoccer.perception.synthetic_frame import BALL_RGB
from mjsoccer.perception.synthetic_frame import DARKEST_SHADE
from mjsoccer.perception.synthetic_frame import ENEMY_RGB
from mjsoccer.perception.synthetic_frame import FLOOR_RGB
from mjsoccer.perception.synthetic_frame import GOAL_RGB
from mjsoccer.perception.synthetic_frame import WALL_RGB
from mjsoccer.perception.synthetic_frame import representative_frame

REFERENCE_WIDTH, REFERENCE_HEIGHT = 160, 120
FOV_DEG = 30.0
SUBPIXEL_BITS = 4
SUBPIXEL = 1 << SUBPIXEL_BITS
BODY_RGB = (0.2, 0.2, 0.2)
PERCEPTION_PACKAGE = pathlib.Path(perception.__file__).parent


# ----------------------------------------------------------------- drawing --

class Canvas:
  """An RGB image of one scene; shapes are given in 160x120 reference pixels."""

  def __init__(self, width=REFERENCE_WIDTH, height=REFERENCE_HEIGHT):
    self.width, self.height = width, height
    self.scale = width / REFERENCE_WIDTH
    self.image = np.empty((height, width, 3), np.uint8)
    self.image[:height // 2] = rgb8(WALL_RGB)
    self.image[height // 2:] = rgb8(FLOOR_RGB)

  def _point(self, x, y):
    # Continuous coordinates (pixel i covers [i, i + 1)) to cv2 fixed point.
    return (round((x * self.scale - 0.5) * SUBPIXEL),
            round((y * self.scale - 0.5) * SUBPIXEL))

  def _blank(self):
    return np.zeros((self.height, self.width), np.uint8)

  def disc(self, cx, cy, radius, rgb=BALL_RGB, **shading):
    mask = self._blank()
    cv2.circle(mask, self._point(cx, cy), round(radius * self.scale * SUBPIXEL),
               1, -1, cv2.LINE_8, SUBPIXEL_BITS)
    return self.paint(mask, rgb, **shading)

  def polygon(self, points, rgb, **shading):
    mask = self._blank()
    corners = np.array([self._point(x, y) for x, y in points], np.int32)
    cv2.fillConvexPoly(mask, corners, 1, cv2.LINE_8, SUBPIXEL_BITS)
    return self.paint(mask, rgb, **shading)

  def box(self, x0, y0, x1, y1, rgb=ENEMY_RGB, **shading):
    """Columns x0..x1-1 and rows y0..y1-1 (reference pixels, scaled exactly)."""
    s = self.scale
    mask = self._blank()
    cv2.rectangle(mask, (round(x0 * s), round(y0 * s)),
                  (round(x1 * s) - 1, round(y1 * s) - 1), 1, -1)
    return self.paint(mask, rgb, **shading)

  def paint(self, mask, rgb, top_shade=1.0, bottom_shade=DARKEST_SHADE):
    """Fills ``mask`` with ``rgb`` lit from above: brightness falls linearly
    from ``top_shade`` on its top row to ``bottom_shade`` on its bottom row."""
    mask = mask.astype(bool)
    rows = np.flatnonzero(mask.any(axis=1))
    shade = np.ones(self.height)
    shade[rows[0]:rows[-1] + 1] = np.linspace(top_shade, bottom_shade,
                                              rows[-1] - rows[0] + 1)
    colour = np.outer(shade, rgb) * 255
    rows_of_pixels = np.nonzero(mask)[0]
    self.image[mask] = np.round(colour[rows_of_pixels]).astype(np.uint8)
    return mask


def rgb8(rgb):
  return tuple(int(round(255 * c)) for c in rgb)


def hsv_colour(hue, saturation=220, value=220):
  """The RGB (floats) of one OpenCV HSV colour."""
  pixel = np.array([[[hue, saturation, value]]], np.uint8)
  return tuple(cv2.cvtColor(pixel, cv2.COLOR_HSV2RGB)[0, 0] / 255)


def goal_quad(x0, x1, left_height, right_height, horizon=REFERENCE_HEIGHT / 2):
  """Goal face as a trapezoid centred on the horizon (camera at mid-height)."""
  return [(x0, horizon - left_height / 2), (x1, horizon - right_height / 2),
          (x1, horizon + right_height / 2), (x0, horizon + left_height / 2)]


def degrees_to_reference_pixels(angle_deg):
  return angle_deg * REFERENCE_WIDTH / FOV_DEG


def pinhole_height(height_m, depth_m):
  focal_px = REFERENCE_WIDTH / 2 / math.tan(math.radians(FOV_DEG / 2))
  return focal_px * height_m / depth_m


# ------------------------------------------------------------ segmentation --

def test_masks_match_shaded_objects_exactly():
  canvas = Canvas()
  ball = canvas.disc(40, 80, 12)
  goal = canvas.polygon(goal_quad(70, 110, 20, 20), GOAL_RGB, top_shade=0.9)
  enemy = canvas.box(120, 40, 150, 84)
  masks = segment(canvas.image, DEFAULT_THRESHOLDS)
  np.testing.assert_array_equal(masks.ball, ball)
  np.testing.assert_array_equal(masks.goal, goal)
  np.testing.assert_array_equal(masks.enemy, enemy)
  assert masks.ball.dtype == np.bool_ and masks.ball.shape == (120, 160)


@pytest.mark.parametrize("shade", [DARKEST_SHADE, 0.7, 1.0])
def test_edge_blends_never_land_in_a_third_objects_mask(shade):
  colours = {"ball": BALL_RGB, "goal": GOAL_RGB, "enemy": ENEMY_RGB,
             "floor": FLOOR_RGB, "wall": WALL_RGB, "body": BODY_RGB}
  mix = np.linspace(0.0, 1.0, 101)[:, None]
  for name in ("ball", "goal", "enemy"):
    for other, rgb in colours.items():
      if other == name:
        continue
      blend = (mix * colours[name] + (1 - mix) * np.array(rgb)) * shade
      image = np.round(blend * 255).astype(np.uint8)[None]
      masks = segment(image, DEFAULT_THRESHOLDS)
      for third in {"ball", "goal", "enemy"} - {name, other}:
        hits = mix[getattr(masks, third)[0], 0]
        assert hits.size == 0, (
            f"{name}/{other} blends {hits} fall in the {third} mask")
      assert getattr(masks, name)[0, -1], f"pure {name} at shade {shade} missed"


@pytest.mark.parametrize("hue", [175, 3])
def test_red_hue_wraps_around_zero(hue):
  canvas = Canvas()
  ball = canvas.disc(80, 80, 10, rgb=hsv_colour(hue))
  masks = segment(canvas.image, DEFAULT_THRESHOLDS)
  np.testing.assert_array_equal(masks.ball, ball)
  assert not masks.goal.any() and not masks.enemy.any()


def test_unwrapped_range_excludes_hues_outside_it():
  canvas = Canvas()
  canvas.disc(80, 80, 10, rgb=hsv_colour(175))
  narrow = ColourThresholds(ball=HSVRange(0, 10, 100, 255, 50, 255),
                            goal=DEFAULT_THRESHOLDS.goal,
                            enemy=DEFAULT_THRESHOLDS.enemy,
                            min_blob_fraction=0.0005)
  assert not segment(canvas.image, narrow).ball.any()


# ---------------------------------------------------------------- features --

def test_features_use_continuous_coordinates_and_exclusive_boxes():
  canvas = Canvas()
  canvas.box(10, 40, 20, 70)
  features = extract_features(segment(canvas.image, DEFAULT_THRESHOLDS))
  enemy = features.enemy
  assert enemy.visible and not features.ball.visible
  assert enemy.centroid_x == pytest.approx(15.0)
  assert enemy.centroid_y == pytest.approx(55.0)
  assert enemy.area == 10 * 30
  assert enemy.bbox == (10, 40, 20, 70)
  assert (features.width, features.height) == (160, 120)


def test_largest_blob_ignores_specks_and_small_blobs_are_not_seen():
  canvas = Canvas()
  canvas.disc(100, 80, 10)
  canvas.box(4, 20, 7, 23, rgb=BALL_RGB)  # 9-pixel speck, labelled first.
  ball = extract_features(segment(canvas.image, DEFAULT_THRESHOLDS)).ball
  assert ball.centroid_x == pytest.approx(100.0, abs=0.1)
  assert ball.bbox[0] > 80 and ball.bbox[1] > 60

  speck_only = Canvas()
  speck_only.box(4, 100, 7, 103, rgb=BALL_RGB)  # 9 < 10 pixels (0.0005 * area)
  masks = segment(speck_only.image, DEFAULT_THRESHOLDS)
  assert masks.ball.sum() == 9
  assert not extract_features(masks).ball.visible


def test_goal_edge_heights_ignore_a_one_pixel_column():
  canvas = Canvas()
  drawn = canvas.polygon(goal_quad(60, 100, 24, 16), GOAL_RGB)
  columns = np.flatnonzero(drawn.any(axis=0))
  left, right = drawn[:, columns[0]].sum(), drawn[:, columns[-1]].sum()
  assert left > right + 4  # A trapezoid taller on the left.
  canvas.box(columns[0] - 1, 59, columns[0], 61, rgb=GOAL_RGB)  # 2-px sliver.
  goal = extract_features(segment(canvas.image, DEFAULT_THRESHOLDS)).goal
  assert goal.bbox[0] == columns[0] - 1
  assert (goal.left_edge_height, goal.right_edge_height) == (left, right)


# --------------------------------------------------------------- quantisers --

def _percept(canvas, perceiver=None):
  return (perceiver or Perception())(canvas.image)


@pytest.mark.parametrize("cx, position", [(30, "left"), (52, "left"),
                                          (56, "center"), (104, "center"),
                                          (108, "right"), (140, "right")])
def test_ball_position_is_the_third_of_the_width_holding_its_centroid(
    cx, position):
  canvas = Canvas()
  canvas.disc(cx, 80, 12)
  percept = _percept(canvas)
  assert states.ball_label(percept.ball_code) == f"ball:{position}/medium"


@pytest.mark.parametrize("distance_m, size", [(0.3, "large"), (0.5, "medium"),
                                              (1.2, "small")])
@pytest.mark.parametrize("width, height", [(80, 60), (160, 120)])
def test_ball_size_follows_its_distance_at_any_resolution(
    distance_m, size, width, height):
  diameter = degrees_to_reference_pixels(sphere_angle_deg(0.06, distance_m))
  below_horizon = degrees_to_reference_pixels(
      math.degrees(math.atan(0.02 / distance_m)))  # Ball centre 2 cm lower.
  canvas = Canvas(width, height)
  canvas.disc(80, 60 + below_horizon, diameter / 2)
  assert states.ball_label(_percept(canvas).ball_code) == f"ball:center/{size}"


def test_ball_cut_by_the_image_border_keeps_its_size():
  diameter = degrees_to_reference_pixels(sphere_angle_deg(0.06, 0.3))
  canvas = Canvas()
  canvas.disc(8, 80, diameter / 2)  # Most of it is left of the image.
  assert states.ball_label(_percept(canvas).ball_code) == "ball:left/large"


@pytest.mark.parametrize("distance_m, size", [(0.35, "large"), (0.6, "medium"),
                                              (1.2, "small")])
def test_enemy_size_follows_its_apparent_height(distance_m, size):
  height = degrees_to_reference_pixels(upright_angle_deg(ENEMY_HEIGHT_M, distance_m))
  width = degrees_to_reference_pixels(
      math.degrees(2 * math.atan(0.08 / distance_m)))  # 0.16 m wide.
  canvas = Canvas()
  canvas.box(round(80 - width / 2), round(60 - height / 2),
             round(80 + width / 2), round(60 + height / 2))
  assert state_label("r", _percept(canvas).state_r) == f"enemy:center/{size}"


@pytest.mark.parametrize("distance_m, size", [(0.5, "large"), (1.0, "medium"),
                                              (1.8, "small")])
def test_goal_size_follows_its_apparent_height(distance_m, size):
  height = degrees_to_reference_pixels(upright_angle_deg(0.10, distance_m))
  canvas = Canvas()
  canvas.polygon(goal_quad(50, 110, height, height), GOAL_RGB)
  goal = states.goal_label(_percept(canvas).goal_code)
  assert goal == f"goal:center/{size}/front"


@pytest.mark.parametrize("off_axis_deg, orientation", [(40.0, "left"),
                                                       (10.0, "front"),
                                                       (-10.0, "front"),
                                                       (-40.0, "right")])
def test_goal_orientation_from_its_edge_heights(off_axis_deg, orientation):
  # Robot 1 m from the goal centre, off_axis_deg to the left of its axis
  # (negative: right), facing the centre: the posts' depths differ.
  offset = 0.25 * math.sin(math.radians(off_axis_deg))
  left = pinhole_height(0.10, 1.0 - offset)
  right = pinhole_height(0.10, 1.0 + offset)
  canvas = Canvas()
  canvas.polygon(goal_quad(50, 110, left, right), GOAL_RGB)
  goal = states.goal_label(_percept(canvas).goal_code)
  assert goal == f"goal:center/medium/{orientation}"


def test_flat_goal_face_ratio_30_degrees_off_axis_at_1m():
  assert post_height_ratio(30.0, 1.0) == pytest.approx(1.125 / 0.875)


SCENES = {
    "ball:left/medium goal:center/small/front enemy:right/medium":
        dict(ball=(30, 78, 14), goal=goal_quad(60, 100, 16, 16),
             enemy=(116, 36, 146, 76)),
    "ball:center/large goal:left/medium/left enemy:lost-left":
        dict(ball=(80, 90, 30), goal=goal_quad(4, 44, 40, 28)),
    "ball:right/small goal:right/large/right enemy:center/large":
        dict(ball=(140, 64, 2.5), goal=goal_quad(112, 160, 52, 70),
             enemy=(60, 6, 100, 114)),
}


def _draw_scene(width, height, ball=None, goal=None, enemy=None):
  canvas = Canvas(width, height)
  if goal is not None:
    canvas.polygon(goal, GOAL_RGB)
  if enemy is not None:
    canvas.box(*enemy)
  if ball is not None:
    canvas.disc(*ball)
  return canvas


@pytest.mark.parametrize("label", sorted(SCENES))
def test_same_scene_at_two_resolutions_gives_the_same_state(label):
  small = _percept(_draw_scene(80, 60, **SCENES[label]))
  large = _percept(_draw_scene(160, 120, **SCENES[label]))
  assert large.label("c") == label
  assert (small.state_g, small.state_r, small.state_c) == (
      large.state_g, large.state_r, large.state_c)


# ------------------------------------------------------------------ memory --

def test_ball_and_goal_leaving_at_the_left_edge_are_lost_left():
  perceiver = Perception()
  perceiver.reset(initial_side=states.SIDE_RIGHT)
  for x in (100, 60, 20, 2):  # Drifts left and out of view.
    canvas = Canvas()
    canvas.polygon(goal_quad(x - 20, x + 20, 16, 16), GOAL_RGB)
    canvas.disc(x, 80, 8)
    percept = perceiver(canvas.image)
    assert percept.features.ball.visible and percept.features.goal.visible
  percept = perceiver(Canvas().image)
  assert percept.ball_code == states.BALL_LOST_LEFT
  assert percept.goal_code == states.GOAL_LOST_LEFT
  assert percept.label("g") == "ball:lost-left goal:lost-left"
  assert percept.enemy_code == states.ENEMY_LOST_RIGHT  # Never seen: initial.


def test_enemy_leaving_at_the_right_edge_is_lost_right():
  perceiver = Perception()
  for x in (60, 100, 150):
    canvas = Canvas()
    canvas.box(x, 40, x + 20, 80)
    assert perceiver(canvas.image).features.enemy.visible
  percept = perceiver(Canvas().image)
  assert percept.enemy_code == states.ENEMY_LOST_RIGHT
  assert percept.label("r") == "enemy:lost-right"
  assert percept.ball_code == states.BALL_LOST_LEFT  # Never seen: initial.


def test_reset_restores_the_initial_side():
  perceiver = Perception()
  canvas = Canvas()
  canvas.disc(140, 80, 8)
  canvas.polygon(goal_quad(120, 150, 16, 16), GOAL_RGB)
  canvas.box(100, 40, 118, 80)
  perceiver(canvas.image)
  assert perceiver(Canvas().image).label("c") == (
      "ball:lost-right goal:lost-right enemy:lost-right")
  perceiver.reset()
  assert perceiver(Canvas().image).label("c") == (
      "ball:lost-left goal:lost-left enemy:lost-left")
  perceiver.reset(initial_side=states.SIDE_RIGHT)
  assert perceiver(Canvas().image).label("c") == (
      "ball:lost-right goal:lost-right enemy:lost-right")
  assert perceiver.memory.last_ball_bbox is None


def test_reset_rejects_a_side_that_is_not_one():
  with pytest.raises(ValueError, match="SIDE_LEFT"):
    Perception().reset(initial_side=2)


def _ball_beside_enemy(ball_x):
  canvas = Canvas()
  canvas.polygon(goal_quad(20, 60, 16, 16), GOAL_RGB)
  canvas.box(90, 40, 120, 84)
  if ball_x is not None:
    canvas.disc(ball_x, 70, 6)
  return canvas


def test_ball_hidden_behind_the_enemy_is_occluded():
  perceiver = Perception()
  seen = perceiver(_ball_beside_enemy(ball_x=76).image)  # Left half, by it.
  assert seen.features.ball.visible and seen.features.enemy.visible
  hidden = perceiver(_ball_beside_enemy(ball_x=None).image)
  assert hidden.ball_code == states.BALL_OCCLUDED
  assert states.is_occluded_substate(hidden.state_c)
  assert hidden.label("c") == (
      "ball:occluded goal:left/small/front enemy:center/medium")
  # S^g has no occluded state: the ball is lost where it was last seen.
  assert hidden.label("g") == "ball:lost-left goal:left/small/front"
  assert hidden.state_c == states.encode_c(
      states.BALL_OCCLUDED, hidden.goal_code, hidden.enemy_code)


def test_ball_vanishing_far_from_the_enemy_is_lost_not_occluded():
  perceiver = Perception()
  perceiver(_ball_beside_enemy(ball_x=140).image)  # Right of the enemy, far.
  percept = perceiver(_ball_beside_enemy(ball_x=None).image)
  # Ball box 134..146, enemy 90..120 grown by 2 degrees (10.7 px): no overlap.
  assert percept.ball_code == states.BALL_LOST_RIGHT
  assert not states.is_occluded_substate(percept.state_c)


def test_occlusion_needs_a_visible_enemy():
  perceiver = Perception()
  perceiver(_ball_beside_enemy(ball_x=76).image)
  percept = perceiver(Canvas().image)
  assert percept.ball_code == states.BALL_LOST_LEFT


def test_same_image_twice_gives_the_same_percept():
  perceiver = Perception()
  perceiver(_ball_beside_enemy(ball_x=76).image)
  for image in (_ball_beside_enemy(ball_x=None).image,
                _ball_beside_enemy(ball_x=84).image, Canvas().image):
    first, second = perceiver(image), perceiver(image)
    assert (first.ball_code, first.goal_code, first.enemy_code,
            first.state_g, first.state_r, first.state_c) == (
                second.ball_code, second.goal_code, second.enemy_code,
                second.state_g, second.state_r, second.state_c)
    assert first.features == second.features


def test_percepts_do_not_share_or_expose_writable_masks():
  perceiver = Perception()
  image = representative_frame()
  first, second = perceiver(image), perceiver(image)
  assert not np.shares_memory(first.masks.ball, second.masks.ball)
  with pytest.raises(ValueError):
    first.masks.ball[0, 0] = True


# ------------------------------------------------------------- bad inputs --

@pytest.mark.parametrize("image, expected", [
    (np.zeros((120, 160, 3), np.float32), "dtype float32"),
    (np.zeros((120, 160), np.uint8), r"shape \(120, 160\)"),
    (np.zeros((120, 160, 4), np.uint8), r"shape \(120, 160, 4\)"),
    (np.zeros((0, 160, 3), np.uint8), "non-empty"),
    ([[0, 0, 0]], "numpy array; got list"),
])
def test_bad_images_are_rejected_with_what_was_expected(image, expected):
  with pytest.raises(ValueError, match="HxWx3 uint8|non-empty") as error:
    Perception()(image)
  assert error.match(expected)


@pytest.mark.parametrize("fields, expected", [
    (dict(s_min=300), r"s_min = 300 is out of range; expected 0\.\.255"),
    (dict(h_max=180), r"h_max = 180 is out of range; expected 0\.\.179"),
    (dict(v_min=-1), r"v_min = -1 is out of range"),
    (dict(h_min=1.5), "h_min must be an integer"),
    (dict(s_min=200, s_max=100), "s_min = 200 exceeds s_max = 100"),
])
def test_hsv_ranges_out_of_range_name_the_field(fields, expected):
  values = dict(h_min=0, h_max=10, s_min=100, s_max=255, v_min=50, v_max=255)
  values.update(fields)
  with pytest.raises(ValueError, match=expected):
    HSVRange(**values)


def test_bad_min_blob_fraction_and_quantiser_configs_are_rejected():
  with pytest.raises(ValueError, match="min_blob_fraction = 1.5"):
    ColourThresholds(DEFAULT_THRESHOLDS.ball, DEFAULT_THRESHOLDS.goal,
                     DEFAULT_THRESHOLDS.enemy, min_blob_fraction=1.5)
  with pytest.raises(ValueError, match="ball_small_below_deg = 10.0 must be"):
    QuantiserConfig(ball_small_below_deg=10.0, ball_large_from_deg=5.0)
  with pytest.raises(ValueError, match="goal_orientation_tolerance = 0"):
    QuantiserConfig(goal_orientation_tolerance=0.0)
  with pytest.raises(ValueError, match="occlusion_margin_deg must be a finite"):
    QuantiserConfig(occlusion_margin_deg=math.nan)
  with pytest.raises(ValueError, match="horizontal_fov_deg = 0"):
    PerceptionConfig(horizontal_fov_deg=0)


# ------------------------------------------------------------- JSON files --

def test_thresholds_round_trip_through_json(tmp_path):
  custom = ColourThresholds(ball=HSVRange(175, 5, 90, 250, 40, 255),
                            goal=HSVRange(95, 125, 80, 255, 30, 240),
                            enemy=HSVRange(22, 32, 160, 255, 60, 255),
                            min_blob_fraction=0.001)
  path = tmp_path / "thresholds.json"
  save_thresholds(custom, path)
  assert load_thresholds(path) == custom
  save_thresholds(DEFAULT_THRESHOLDS, path)  # Overwrites in place.
  assert load_thresholds(path) == DEFAULT_THRESHOLDS
  assert os.listdir(tmp_path) == ["thresholds.json"]  # No temporary left.


def test_default_thresholds_come_from_the_packaged_file():
  packaged = PERCEPTION_PACKAGE / "default_thresholds.json"
  assert load_thresholds(packaged) == DEFAULT_THRESHOLDS
  assert DEFAULT_THRESHOLDS.ball.wraps and not DEFAULT_THRESHOLDS.goal.wraps


def _write(tmp_path, content):
  path = tmp_path / "thresholds.json"
  path.write_text(content if isinstance(content, str) else json.dumps(content))
  return path


def test_threshold_file_with_an_unknown_key_names_file_and_key(tmp_path):
  data = DEFAULT_THRESHOLDS.to_dict()
  data["colour"] = "red"
  path = _write(tmp_path, data)
  with pytest.raises(ValueError,
                     match=r"thresholds\.json.*unknown key\(s\) colour"):
    load_thresholds(path)


def test_threshold_file_problems_are_explained(tmp_path):
  data = DEFAULT_THRESHOLDS.to_dict()
  del data["goal"]
  with pytest.raises(ValueError, match=r"missing key\(s\) goal"):
    load_thresholds(_write(tmp_path, data))
  data = DEFAULT_THRESHOLDS.to_dict()
  data["enemy"]["h_max"] = 200
  with pytest.raises(ValueError, match="enemy: h_max = 200 is out of range"):
    load_thresholds(_write(tmp_path, data))
  with pytest.raises(ValueError, match="is not valid JSON"):
    load_thresholds(_write(tmp_path, "{ball: red"))
  with pytest.raises(FileNotFoundError, match="missing.json.*save_thresholds"):
    load_thresholds(tmp_path / "missing.json")


# ---------------------------------------------------------------- the rest --

def test_perception_never_imports_the_simulator():
  for source in PERCEPTION_PACKAGE.glob("*.py"):
    tree = ast.parse(source.read_text())
    for node in ast.walk(tree):
      if isinstance(node, ast.Import):
        names = [alias.name for alias in node.names]
      elif isinstance(node, ast.ImportFrom):
        names = [node.module or ""]
      else:
        continue
      for name in names:
        assert name.split(".")[0] not in ("mujoco", "dm_control"), (
            f"{source.name} imports {name}")


def test_time_perception_measures_a_frame_with_all_three_objects():
  percept = Perception()(representative_frame(80, 60))
  assert percept.label("c") == (
      "ball:left/medium goal:center/small/front enemy:right/medium")
  seconds = time_perception(80, 60, repeats=50)
  assert 0.0 < seconds < 5e-3


def _random_scene(rng: np.random.Generator, width: int, height: int):
  """Features of a random scene: boxes anywhere (often touching, so the
  occlusion test is reached), goal edges 0 to full height, some unseen."""
  from mjsoccer.perception.features import GoalFeatures
  from mjsoccer.perception.features import ObjectFeatures
  from mjsoccer.perception.features import SceneFeatures

  def box():
    x0, y0 = int(rng.integers(0, width - 1)), int(rng.integers(0, height - 1))
    return (x0, y0, int(rng.integers(x0 + 1, width + 1)), int(rng.integers(y0 + 1, height + 1)))

  def seen():
    return bool(rng.random() < 0.6)

  def obj():
    x0, y0, x1, y1 = box()
    return ObjectFeatures(seen(), float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)),
                          int(rng.integers(1, 50)), (x0, y0, x1, y1))
  ball, enemy = obj(), obj()
  x0, y0, x1, y1 = box()
  edges = rng.integers(0, y1 - y0 + 1, size=2)
  if rng.random() < 0.2:
    edges[rng.integers(2)] = 0
  goal = GoalFeatures(seen(), float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)),
                      int(rng.integers(1, 500)), (x0, y0, x1, y1), int(edges[0]), int(edges[1]))
  return SceneFeatures(ball, goal, enemy, width, height)


@pytest.mark.parametrize("width, height", [(80, 60), (160, 120)])
def test_the_one_scene_quantiser_gives_the_batch_quantisers_codes(width, height):
  """`quantise_scene` (the rendered env's and the robot's) and
  `quantise_batch` (the trainer's) are one rule: over random scene sequences
  they give the same codes and remember the same sides and boxes."""
  from mjsoccer.perception.features import FeatureBatch
  from mjsoccer.perception.quantise import ObjectMemory
  from mjsoccer.perception.quantise import quantise_batch
  from mjsoccer.perception.quantise import quantise_scene
  from mjsoccer.perception.quantise import remember

  rng = np.random.default_rng(7)
  config = PerceptionConfig()
  occluded = 0
  for _ in range(40):
    side = int(rng.integers(2))
    batch_memory = ObjectMemory(1, side)
    memory = perception.SceneMemory(side, side, side, None)
    for _ in range(50):
      scene = _random_scene(rng, width, height)
      expected = quantise_batch(FeatureBatch.from_scenes([scene]), batch_memory,
                                config.quantiser, config.horizontal_fov_deg)
      codes = quantise_scene(scene, memory, config.quantiser, config.horizontal_fov_deg)
      assert codes == type(codes)(*(int(getattr(expected, f)[0])
                                    for f in ("ball", "ball_g", "goal", "enemy")))
      occluded += codes.ball == states.BALL_OCCLUDED
      batch_memory.update(FeatureBatch.from_scenes([scene]))
      memory = remember(memory, scene)
      assert memory == batch_memory.scene(0)
  assert occluded > 20  # The occlusion rule was reached, not only skipped.
