"""Tests of the real robot's video sources and camera-loss detection."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from mjsoccer.realrobot import video

SIZE = (160, 120)  # (width, height) written to the test videos.
PERCEPTION_SIZE = (80, 60)
FPS = 30
RED_RGB = (220, 30, 30)
BLUE_RGB = (30, 40, 220)
COLOUR_TOLERANCE = 12  # MJPG's per-channel error on flat colours.


def _write_video(path, frames, fourcc="MJPG"):
  writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), FPS, SIZE)
  assert writer.isOpened(), f"OpenCV cannot write {fourcc} to {path}"
  for frame in frames:
    writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
  writer.release()
  return path


def _frame(rgb):
  """Left half ``rgb``, right half blue: shows both channel order and size."""
  frame = np.empty((SIZE[1], SIZE[0], 3), np.uint8)
  frame[:, :SIZE[0] // 2] = rgb
  frame[:, SIZE[0] // 2:] = BLUE_RGB
  return frame


def _camera(source, **config):
  return video.Camera(source, video.CameraConfig(
      width=PERCEPTION_SIZE[0], height=PERCEPTION_SIZE[1], **config))


class FakeClock:

  def __init__(self):
    self.now = 0.0

  def __call__(self):
    return self.now

  def sleep(self, seconds):
    self.now += seconds


@pytest.mark.parametrize("fourcc,suffix", [("MJPG", ".avi"), ("mp4v", ".mp4")])
def test_a_video_file_gives_rgb_frames_at_the_perception_size(tmp_path, fourcc,
                                                              suffix):
  path = _write_video(tmp_path / f"clip{suffix}", [_frame(RED_RGB)] * 5, fourcc)
  source = video.OpenCVSource(str(path))
  assert source.is_file and not source.paced
  assert source.fps == pytest.approx(FPS)
  camera = _camera(source)
  frame = camera.read()
  assert frame.image.shape == (PERCEPTION_SIZE[1], PERCEPTION_SIZE[0], 3)
  assert frame.image.dtype == np.uint8
  # Channel order: the left half is red in RGB, the right half blue.
  left = frame.image[:, 5:PERCEPTION_SIZE[0] // 2 - 5].reshape(-1, 3).mean(0)
  right = frame.image[:, PERCEPTION_SIZE[0] // 2 + 5:-5].reshape(-1, 3).mean(0)
  np.testing.assert_allclose(left, RED_RGB, atol=COLOUR_TOLERANCE)
  np.testing.assert_allclose(right, BLUE_RGB, atol=COLOUR_TOLERANCE)
  camera.close()


def test_a_video_file_that_ends_loses_the_camera(tmp_path):
  path = _write_video(tmp_path / "short.avi", [_frame(RED_RGB)] * 4)
  camera = _camera(video.OpenCVSource(str(path)))
  assert [camera.read().index for _ in range(4)] == [0, 1, 2, 3]
  with pytest.raises(video.CameraLostError, match=r"short\.avi.*ended after 4"):
    camera.read()
  assert camera.stats.losses == 1


def test_black_frames_are_skipped_and_too_many_lose_the_camera(tmp_path):
  black = np.zeros((SIZE[1], SIZE[0], 3), np.uint8)
  frames = [_frame(RED_RGB), black, black, _frame(RED_RGB)] + [black] * 6
  path = _write_video(tmp_path / "black.avi", frames)
  camera = _camera(video.OpenCVSource(str(path)), max_failures=5)
  assert camera.read().index == 0
  second = camera.read()  # The two black frames in between are skipped.
  assert second.index == 1 and camera.stats.black == 2
  with pytest.raises(video.CameraLostError, match="5 dropped or black frames"):
    camera.read()


def test_dropped_frames_are_counted_and_a_run_of_them_loses_the_camera():
  good = np.full((60, 80, 3), 128, np.uint8)
  pattern = {1: None, 2: None}  # Frames 1 and 2 fail to read.
  source = video.SyntheticSource(lambda i: pattern.get(i, good) if i < 5 else None)
  clock = FakeClock()
  camera = video.Camera(source, video.CameraConfig(max_failures=3),
                        clock=clock, sleep=clock.sleep)
  assert camera.read().index == 0
  assert camera.read().index == 1
  assert camera.stats.dropped == 2
  assert camera.read().index == 2
  with pytest.raises(video.CameraLostError, match="3 failed reads in a row"):
    camera.read()


def test_a_camera_without_good_frames_for_the_timeout_is_lost():
  clock = FakeClock()
  good = np.full((60, 80, 3), 128, np.uint8)

  def make(index):
    if index == 0:
      return good
    clock.now += 0.3  # A slow read that fails.
    return None

  camera = video.Camera(video.SyntheticSource(make),
                        video.CameraConfig(max_failures=100, lost_timeout_s=1.0),
                        clock=clock, sleep=clock.sleep)
  camera.read()
  with pytest.raises(video.CameraLostError, match=r"no good frame for 1\.2"):
    camera.read()


def test_waiting_for_the_camera_reports_and_resumes():
  good = np.full((60, 80, 3), 128, np.uint8)
  gone = range(1, 40)  # The camera vanishes for a while.
  source = video.SyntheticSource(lambda i: None if i in gone else good)
  clock = FakeClock()
  messages = []
  camera = video.Camera(
      source, video.CameraConfig(max_failures=5, wait_for_camera=True,
                                 retry_interval_s=0.5, report_interval_s=1.0),
      clock=clock, sleep=clock.sleep, report=messages.append)
  camera.read()
  frame = camera.read()  # Blocks while waiting, then returns frame 40.
  assert frame.index == 1
  assert messages[0].startswith("camera lost") and "waiting" in messages[0]
  assert messages[-1].startswith("camera is back")
  assert 2 <= len(messages) <= 5  # Reported now and then, not every retry.
  assert camera.stats.losses == 1


def test_waiting_can_be_cancelled():
  camera = video.Camera(
      video.SyntheticSource(lambda i: None),
      video.CameraConfig(max_failures=2, wait_for_camera=True),
      sleep=lambda s: None, cancel=lambda: True)
  with pytest.raises(video.ReadCancelled):
    camera.read()


def test_a_missing_file_names_it_and_how_to_list_cameras(tmp_path):
  missing = tmp_path / "nothere.avi"
  with pytest.raises(video.CameraOpenError,
                     match=r"nothere\.avi' does not exist.*v4l2-ctl"):
    video.OpenCVSource(str(missing))


def test_a_bad_camera_index_says_how_to_list_cameras_and_opencv_says_nothing_before(capfd):
  with pytest.raises(video.CameraOpenError,
                     match=r"camera index 97.*v4l2-ctl --list-devices"):
    video.OpenCVSource("97")
  assert "WARN" not in capfd.readouterr().err  # OpenCV's own "can't open camera by index".


def test_a_file_opencv_cannot_decode_is_refused(tmp_path):
  path = tmp_path / "notavideo.avi"
  path.write_bytes(b"this is not a video")
  with pytest.raises(video.CameraOpenError, match="OpenCV cannot read video"):
    video.OpenCVSource(str(path))


def test_a_source_giving_wrong_frames_is_refused():
  camera = _camera(video.SyntheticSource(lambda i: np.zeros((10, 10), np.float32)))
  with pytest.raises(video.CameraError, match=r"\(H, W, 3\) uint8 RGB"):
    camera.read()


def test_source_specs_parse_to_index_url_or_path():
  assert video.parse_source("0") == 0
  assert video.parse_source(2) == 2
  assert video.parse_source("http://host/video.mjpg") == "http://host/video.mjpg"
  assert video.parse_source("clip.avi") == "clip.avi"


class FakeCapture:
  """A `cv2.VideoCapture` stand-in whose camera is unplugged for a while."""

  opened = 0

  def __init__(self, target, *args):
    FakeCapture.opened += 1
    self.target = target

  def isOpened(self):  # pylint: disable=invalid-name
    return True

  def set(self, prop, value):
    return True

  def get(self, prop):
    return FPS if prop == cv2.CAP_PROP_FPS else 0.0

  def read(self):
    if 2 <= FakeCapture.opened < 4:  # Unplugged until the third reopen.
      return False, None
    return True, cv2.cvtColor(_frame(RED_RGB), cv2.COLOR_RGB2BGR)

  def release(self):
    pass


def test_an_unplugged_camera_is_reopened_while_waiting():
  FakeCapture.opened = 0
  source = video.OpenCVSource(0, capture_factory=FakeCapture)
  assert source.is_camera and source.paced and source.fps == FPS
  clock = FakeClock()
  messages = []
  camera = video.Camera(source, video.CameraConfig(
      width=PERCEPTION_SIZE[0], height=PERCEPTION_SIZE[1], max_failures=3,
      wait_for_camera=True), clock=clock, sleep=clock.sleep,
                        report=messages.append)
  source.reopen()  # Unplugged now: reads fail until it has been reopened.
  frame = camera.read()
  assert frame.index == 0 and FakeCapture.opened == 4
  assert "camera index 0" in messages[0] and "waiting" in messages[0]
  assert messages[-1] == "camera is back: camera index 0"
