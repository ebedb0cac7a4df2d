"""Calibration of the colour thresholds on frames rendered by the simulator."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from mjsoccer import tasks
from mjsoccer.perception import DEFAULT_THRESHOLDS
from mjsoccer.perception import HSVRange
from mjsoccer.perception import load_thresholds
from mjsoccer.perception import segment
from mjsoccer.realrobot import calibrate

RENDER_SIZE = (160, 120)
PERCEPTION_SIZE = (80, 60)
MIN_IOU = 0.8
AHEAD = math.pi / 2  # Yaw facing the goal (+y).
# (robot, ball, enemy) poses; every view shows all three objects.
FIT_SCENES = [
    ((0.0, -0.6, AHEAD), (-0.08, -0.2), (0.2, 0.3, 0.0)),
    ((0.3, -0.4, AHEAD + 0.2), (0.2, 0.0), (-0.1, 0.5, AHEAD)),
    ((-0.3, -0.7, AHEAD - 0.3), (-0.1, -0.3), (0.15, -0.1, 0.0)),
]
HELD_OUT_SCENES = [
    ((0.1, -0.8, AHEAD), (0.05, -0.1), (-0.2, 0.2, 0.0)),
    ((-0.2, -0.5, AHEAD - 0.15), (-0.05, 0.2), (0.3, 0.4, AHEAD)),
    ((0.0, 0.0, AHEAD), (0.05, 0.4), (-0.15, 0.6, 0.0)),
    ((0.4, -0.7, AHEAD + 0.4), (0.3, -0.4), (0.15, 0.3, 0.0)),
]
PARKED_ENEMY = (-0.9, -0.9, 0.0)  # Behind the robot: out of view.


def _render(env, scenes, enemy=None):
  frames = []
  for robot, ball, scene_enemy in scenes:
    env.physics.set_pose("robot", *robot)
    env.physics.set_pose("ball", *ball)
    env.physics.set_pose("enemy", *(enemy or scene_enemy))
    frames.append(env.physics.render_robot_camera())
  return frames


@pytest.fixture(scope="module")
def rendered():
  env = tasks.load("shoot_avoid", seed=0, enemy_mode="static",
                   image_width=RENDER_SIZE[0], image_height=RENDER_SIZE[1])
  env.reset()
  frames = dict(fit=_render(env, FIT_SCENES),
                held_out=_render(env, HELD_OUT_SCENES),
                no_enemy=_render(env, FIT_SCENES, enemy=PARKED_ENEMY))
  env.physics.close_renderers()
  return frames


def _pooled_iou(frames, thresholds, size=None):
  """Per object: |fitted & default| / |fitted | default| over all frames."""
  result = {}
  for name in calibrate.OBJECTS:
    inter = union = 0
    for frame in frames:
      if size is not None:
        frame = cv2.resize(frame, size, interpolation=cv2.INTER_AREA)
      fitted = getattr(segment(frame, thresholds), name)
      default = getattr(segment(frame, DEFAULT_THRESHOLDS), name)
      assert default.any(), f"scene without a visible {name}"
      inter += np.count_nonzero(fitted & default)
      union += np.count_nonzero(fitted | default)
    result[name] = inter / union
  return result


@pytest.mark.parametrize("size", [None, PERCEPTION_SIZE])
def test_searched_thresholds_segment_held_out_frames_like_the_defaults(
    rendered, size):
  result = calibrate.calibrate(rendered["fit"])
  assert dict(result.sources) == {"ball": "search", "goal": "search",
                                  "enemy": "search"}
  assert result.warnings == ()
  iou = _pooled_iou(rendered["held_out"], result.thresholds, size)
  assert min(iou.values()) >= MIN_IOU, iou


def _centre_sample(frame, name, half=2):
  mask = getattr(segment(frame, DEFAULT_THRESHOLDS), name)
  rows, cols = np.nonzero(mask)
  y, x = int(np.median(rows)), int(np.median(cols))
  return (x - half, y - half, 2 * half + 1, 2 * half + 1)


def test_sampled_thresholds_segment_held_out_frames_like_the_defaults(rendered):
  frame = rendered["fit"][0]
  samples = {name: [_centre_sample(frame, name)] for name in calibrate.OBJECTS}
  result = calibrate.calibrate(rendered["fit"], samples, sample_frame=0)
  assert set(result.sources.values()) == {"samples"}
  iou = _pooled_iou(rendered["held_out"], result.thresholds)
  assert min(iou.values()) >= MIN_IOU, iou


def test_an_object_out_of_view_keeps_its_base_range_with_a_warning(rendered):
  result = calibrate.calibrate(rendered["no_enemy"])
  assert result.sources["enemy"] == "kept"
  assert result.thresholds.enemy == DEFAULT_THRESHOLDS.enemy
  assert any("no enemy colour found" in w and "--enemy-sample" in w
             for w in result.warnings)


def test_overlapping_ranges_are_warned_about():
  ball = HSVRange(170, 30, 100, 255, 50, 255)  # Reaches into the yellows.
  thresholds = calibrate.ColourThresholds(
      ball=ball, goal=DEFAULT_THRESHOLDS.goal, enemy=DEFAULT_THRESHOLDS.enemy,
      min_blob_fraction=DEFAULT_THRESHOLDS.min_blob_fraction)
  warnings = calibrate.range_overlaps(thresholds)
  assert len(warnings) == 1
  assert warnings[0].startswith("ball and enemy ranges overlap at hue 20..30")
  assert calibrate.range_overlaps(DEFAULT_THRESHOLDS) == []


def test_bad_samples_are_refused_with_the_expected_form(rendered):
  with pytest.raises(ValueError, match="x,y,w,h"):
    calibrate.parse_sample("1,2,3")
  assert calibrate.parse_sample("10,20") == (8, 18, 5, 5)
  with pytest.raises(ValueError, match="outside the 160x120 frame"):
    calibrate.calibrate(rendered["fit"], {"ball": [(500, 500, 4, 4)]})
  grey = (0, 0, 10, 10)  # The black sky above the wall.
  with pytest.raises(ValueError, match="ball samples hold fewer"):
    calibrate.calibrate(rendered["fit"], {"ball": [grey]})


def test_the_command_writes_loadable_thresholds_and_a_preview(rendered, tmp_path,
                                                              capsys):
  paths = []
  for i, frame in enumerate(rendered["fit"]):
    paths.append(str(tmp_path / f"frame{i}.png"))
    cv2.imwrite(paths[-1], cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
  out = tmp_path / "thresholds.json"
  assert calibrate.main(paths + ["--out", str(out)]) == 0
  loaded = load_thresholds(out)
  assert loaded == calibrate.calibrate(rendered["fit"]).thresholds
  preview = cv2.imread(str(tmp_path / "thresholds.png"))
  assert preview is not None and preview.shape[1] >= 2 * RENDER_SIZE[0]
  printed = capsys.readouterr().out
  assert "ball  (search)" in printed and "warning" not in printed


def test_the_command_reads_a_video_file(rendered, tmp_path):
  path = tmp_path / "calibration.avi"
  writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30,
                           RENDER_SIZE)
  for frame in rendered["fit"]:
    for _ in range(2):
      writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
  writer.release()
  out = tmp_path / "from_video.json"
  assert calibrate.main([str(path), "--frames", "3", "--out", str(out)]) == 0
  iou = _pooled_iou(rendered["held_out"], load_thresholds(out))
  assert min(iou.values()) >= MIN_IOU, iou


def test_the_command_reports_an_unreadable_input(tmp_path, capsys):
  code = calibrate.main([str(tmp_path / "missing.png"), "--out",
                         str(tmp_path / "t.json")])
  assert code == 2
  assert "cannot read image" in capsys.readouterr().err
