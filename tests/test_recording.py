"""Tests of mjsoccer.recording (frames, MP4 videos, Rerun files) and replay."""

from __future__ import annotations

import dataclasses
import math
import pathlib

import av
import numpy as np
import pytest
import rerun as rr

from mjsoccer import replay
from mjsoccer.recording import frames
from mjsoccer.recording import rerun_episode
from mjsoccer.recording import video

NUM_STEPS = 20
VIEW_SHAPE = (60, 80)  # Robot camera (H, W); the overhead is twice as tall.
OVERHEAD_SHAPE = (120, 120)
CONTROL_PERIOD_S = 0.1
# Mean absolute error, per channel level, of an H.264 frame at our CRF.
VIDEO_MAE_TOLERANCE = 8.0
# x264 holds this many frames at most before the first bytes reach the file.
MAX_BUFFERED_FRAMES = 100

EXPECTED_ENTITIES = {
    "/meta", "/camera", "/camera/image", "/camera/segmentation",
    "/state/index", "/state/label", "/action/index", "/action/label",
    "/q/bar", *(f"/q/a{a}" for a in range(frames.NUM_ACTIONS)),
    "/reward/step", "/reward/return", "/events/goal", "/events/collision",
    "/log/events", "/field/outline",
    *(f"/field/{name}/{part}" for name in ("robot", "ball", "enemy")
      for part in ("position", "trajectory")),
    "/field/robot/heading", "/field/enemy/heading",
}


def _disc(shape, centre, radius) -> np.ndarray:
  rows, cols = np.mgrid[:shape[0], :shape[1]]
  return (rows - centre[0]) ** 2 + (cols - centre[1]) ** 2 <= radius ** 2


def make_records(n: int = NUM_STEPS, seed: int = 0) -> list[frames.StepRecord]:
  """An episode of `n` steps: the ball moves across the view, goal fixed."""
  rng = np.random.default_rng(seed)
  h, w = VIEW_SHAPE
  records = []
  for step in range(n):
    masks = {
        "goal": np.zeros(VIEW_SHAPE, bool),
        "enemy": _disc(VIEW_SHAPE, (h // 2, w - 12), 8),
        "ball": _disc(VIEW_SHAPE, (h - 15, 10 + 3 * step), 6),
    }
    masks["goal"][5:15, 20:60] = True
    image = np.empty((h, w, 3), np.uint8)
    image[:] = (40, 140, 40)
    for name in frames.PAINT_ORDER:
      image[masks[name]] = frames.OBJECT_COLOURS[name]
    noise = rng.integers(-10, 11, image.shape)
    image = np.clip(image + noise, 0, 255).astype(np.uint8)
    overhead = np.empty(OVERHEAD_SHAPE + (3,), np.uint8)
    overhead[:] = rng.integers(0, 256, 3)
    fraction = step / n
    records.append(frames.StepRecord(
        step=step, sim_time=step * CONTROL_PERIOD_S, image=image, masks=masks,
        overhead=overhead, state_space="c", state=int(rng.integers(3770)),
        state_label="ball:center/large goal:left/small/front enemy:lost-left",
        action=step % frames.NUM_ACTIONS, action_label="L:forward R:stop",
        q_values=rng.normal(size=frames.NUM_ACTIONS),
        reward=1.0 if step == n - 1 else 0.0,
        events={"goal": step == n - 1, "collision": step == 5},
        poses={"robot": (-0.5 + fraction, -0.5, math.pi / 2),
               "ball": (0.0, fraction, 0.0),
               "enemy": (0.3, 0.3, math.pi)}))
  return records


@pytest.fixture(scope="module")
def records() -> list[frames.StepRecord]:
  return make_records()


@pytest.fixture
def strict_rerun():
  """Makes misuse of the Rerun API raise instead of warning."""
  previous = rr.strict_mode()
  rr.set_strict_mode(True)
  yield
  rr.set_strict_mode(previous)


@pytest.fixture(scope="module")
def rrd_path(tmp_path_factory, records) -> pathlib.Path:
  path = tmp_path_factory.mktemp("rrd") / "episode.rrd"
  previous = rr.strict_mode()
  rr.set_strict_mode(True)
  try:
    count = rerun_episode.record_episode(
        path, records, recording_name="test episode",
        metadata={"method": "q-learning", "seed": 0, "episode": 3,
                  "outcome": "goal"})
  finally:
    rr.set_strict_mode(previous)
  assert count == NUM_STEPS
  return path


def _leftovers(directory: pathlib.Path) -> list[str]:
  return sorted(p.name for p in directory.iterdir() if p.name.startswith("."))


# Frames.


def test_overlay_tints_masked_pixels_only(records):
  record = records[0]
  image = np.random.default_rng(1).integers(0, 256, VIEW_SHAPE + (3,),
                                            dtype=np.uint8)
  overlay = frames.segmentation_overlay(image, record.masks)
  assert overlay.shape == image.shape
  assert overlay.dtype == np.uint8
  any_mask = np.logical_or.reduce(list(record.masks.values()))
  np.testing.assert_array_equal(overlay[~any_mask], image[~any_mask])
  goal = record.masks["goal"]  # Rows 5-14, columns 20-59.
  interior = np.zeros_like(goal)
  interior[6:14, 21:59] = True
  blue = np.array(frames.OBJECT_COLOURS["goal"])
  expected = np.round((image[interior] + blue) / 2)  # Half tint.
  np.testing.assert_allclose(overlay[interior], expected, atol=1)
  outline = goal & ~interior
  np.testing.assert_array_equal(overlay[outline],
                                np.broadcast_to(blue, (outline.sum(), 3)))


def test_overlay_rejects_unknown_and_misshapen_masks(records):
  image = records[0].image
  with pytest.raises(ValueError, match=r"unknown mask name\(s\) \['net'\]"):
    frames.segmentation_overlay(image, {"net": np.zeros(VIEW_SHAPE, bool)})
  with pytest.raises(ValueError, match="mask 'ball' has shape"):
    frames.segmentation_overlay(image, {"ball": np.zeros((3, 3), bool)})


def test_class_id_image_puts_ball_in_front_of_goal():
  goal = np.ones((4, 4), bool)
  ball = np.zeros((4, 4), bool)
  ball[1, 1] = True
  ids = frames.class_id_image({"goal": goal, "ball": ball}, (4, 4))
  assert ids[1, 1] == frames.OBJECT_CLASS_IDS["ball"]
  assert ids[0, 0] == frames.OBJECT_CLASS_IDS["goal"]
  assert frames.class_id_image({}, (4, 4)).max() == frames.BACKGROUND_CLASS_ID


def test_side_by_side_scales_robot_view_and_pads_to_even(records):
  record = records[0]
  overhead = record.overhead[:, :-1]  # 120 x 119: odd width.
  frame = frames.side_by_side(overhead, record.image,
                              caption=frames.caption_lines(record))
  scale = OVERHEAD_SHAPE[0] // VIEW_SHAPE[0]
  left = overhead.shape[1] + frames.PANEL_GAP_PX
  robot_panel = frame[:OVERHEAD_SHAPE[0], left:left + VIEW_SHAPE[1] * scale]
  np.testing.assert_array_equal(
      robot_panel, record.image.repeat(scale, axis=0).repeat(scale, axis=1))
  np.testing.assert_array_equal(frame[:OVERHEAD_SHAPE[0], :overhead.shape[1]],
                                overhead)
  assert frame.shape[0] % 2 == 0 and frame.shape[1] % 2 == 0
  caption = frame[OVERHEAD_SHAPE[0]:]
  assert caption.shape[0] >= 3 * frames.CAPTION_LINE_HEIGHT_PX
  assert (caption != frames.CAPTION_BACKGROUND).any(), "no caption text drawn"


def test_caption_names_step_state_action_and_reward(records):
  lines = frames.caption_lines(records[-1])
  text = "\n".join(lines)
  assert f"step {NUM_STEPS - 1}" in text
  assert f"state S^c {records[-1].state}: {records[-1].state_label}" in text
  assert "L:forward R:stop" in text
  assert "reward +1.000" in text and "[goal]" in text


# Videos.


def test_episode_video_decodes_to_every_frame(tmp_path, records):
  path = tmp_path / "episode.mp4"
  assert video.write_episode_video(path, records, fps=10) == NUM_STEPS
  expected_first = frames.video_frame(records[0])
  with av.open(str(path)) as container:
    stream = container.streams.video[0]
    assert stream.codec_context.name == "h264"
    decoded = [f.to_ndarray(format="rgb24") for f in container.decode(stream)]
  assert len(decoded) == NUM_STEPS
  assert decoded[0].shape == expected_first.shape
  error = np.abs(decoded[0].astype(float) - expected_first).mean()
  assert error < VIDEO_MAE_TOLERANCE
  assert _leftovers(tmp_path) == []


def _write_until_on_disk(writer: video.VideoWriter, frame: np.ndarray,
                         directory: pathlib.Path) -> None:
  """Appends `frame` until the encoder has put a partial file on disk."""
  for _ in range(MAX_BUFFERED_FRAMES):
    writer.append(frame)
    if _leftovers(directory):
      return
  raise AssertionError(f"no partial video after {MAX_BUFFERED_FRAMES} frames")


def test_exception_in_video_writer_leaves_target_untouched(tmp_path, records):
  path = tmp_path / "episode.mp4"
  frame = frames.video_frame(records[0])
  with pytest.raises(RuntimeError, match="training crashed"):
    with video.VideoWriter(path) as writer:
      _write_until_on_disk(writer, frame, tmp_path)
      raise RuntimeError("training crashed")
  assert not path.exists()
  assert _leftovers(tmp_path) == []
  path.write_bytes(b"previous video")
  with pytest.raises(RuntimeError, match="training crashed"):
    with video.VideoWriter(path) as writer:
      _write_until_on_disk(writer, frame, tmp_path)
      raise RuntimeError("training crashed")
  assert path.read_bytes() == b"previous video"
  assert _leftovers(tmp_path) == []


def test_video_writer_rejects_bad_frames(tmp_path):
  path = tmp_path / "episode.mp4"
  with pytest.raises(ValueError, match="needs even width and height"):
    with video.VideoWriter(path) as writer:
      writer.append(np.zeros((11, 10, 3), np.uint8))
  with pytest.raises(ValueError, match="all frames of a video"):
    with video.VideoWriter(path) as writer:
      writer.append(np.zeros((10, 10, 3), np.uint8))
      writer.append(np.zeros((12, 10, 3), np.uint8))
  with pytest.raises(ValueError, match="no frames were appended"):
    with video.VideoWriter(path):
      pass
  with pytest.raises(FileNotFoundError, match="does not exist"):
    video.VideoWriter(tmp_path / "missing" / "episode.mp4")
  assert not path.exists() and _leftovers(tmp_path) == []


# Rerun recordings.


def test_rrd_holds_the_episode(rrd_path):
  summary = rerun_episode.read_rrd_summary(rrd_path)
  missing = EXPECTED_ENTITIES - set(summary["entity_paths"])
  assert not missing, f"entities missing from the .rrd: {sorted(missing)}"
  assert {"step", "sim_time"} <= set(summary["timelines"])
  for entity in ("/camera/image", "/camera/segmentation", "/state/index",
                 "/q/bar", "/field/robot/trajectory"):
    assert summary["entity_rows"][entity] == NUM_STEPS, entity
  assert summary["entity_rows"]["/log/events"] == 2  # One collision, one goal.
  assert summary["has_footer"]
  assert summary["recording_count"] == 1 and summary["blueprint_count"] == 1
  assert summary["application_id"] == rerun_episode.APPLICATION_ID
  assert _leftovers(rrd_path.parent) == []


def test_record_episode_leaves_no_global_recording(tmp_path, records,
                                                   strict_rerun):
  global_before = rr.get_global_data_recording()
  thread_before = rr.get_thread_local_data_recording()
  ids = set()
  for i in range(2):
    path = tmp_path / f"episode_{i}.rrd"
    rerun_episode.record_episode(path, records[:3], recording_name=f"ep {i}",
                                 metadata={})
    ids.add(rerun_episode.read_rrd_summary(path)["recording_id"])
  assert len(ids) == 2
  assert rr.get_global_data_recording() is global_before
  assert rr.get_thread_local_data_recording() is thread_before


def test_failed_recording_leaves_target_untouched(tmp_path, records,
                                                  strict_rerun):
  path = tmp_path / "episode.rrd"
  path.write_bytes(b"previous recording")

  def crashing_episode():
    yield from records[:3]
    raise RuntimeError("training crashed")

  with pytest.raises(RuntimeError, match="training crashed"):
    rerun_episode.record_episode(path, crashing_episode(),
                                 recording_name="ep", metadata={})
  assert path.read_bytes() == b"previous recording"
  bad = [dataclasses.replace(records[0], q_values=np.zeros(4))]
  with pytest.raises(ValueError, match=r"q_values has shape \(4,\)"):
    rerun_episode.record_episode(path, bad, recording_name="ep", metadata={})
  with pytest.raises(ValueError, match="no steps were given"):
    rerun_episode.record_episode(path, [], recording_name="ep", metadata={})
  assert path.read_bytes() == b"previous recording"
  assert _leftovers(tmp_path) == []


def test_record_episode_refuses_when_rerun_is_off(tmp_path, records,
                                                  monkeypatch):
  monkeypatch.setenv("RERUN", "off")
  with pytest.raises(RuntimeError, match="unset RERUN"):
    rerun_episode.record_episode(tmp_path / "episode.rrd", records[:2],
                                 recording_name="ep", metadata={})
  assert list(tmp_path.iterdir()) == []


def test_read_rrd_summary_rejects_other_files(tmp_path):
  with pytest.raises(FileNotFoundError, match="no file at"):
    rerun_episode.read_rrd_summary(tmp_path / "missing.rrd")
  not_rrd = tmp_path / "notes.rrd"
  not_rrd.write_text("not a recording")
  with pytest.raises(ValueError, match="not a readable Rerun .rrd recording"):
    rerun_episode.read_rrd_summary(not_rrd)


# Replay.


def _no_launch(command):
  raise AssertionError(f"replay should not have run {command}")


def test_replay_fails_clearly_on_missing_or_bad_file(tmp_path, capsys):
  assert replay.main([str(tmp_path / "missing.rrd")],
                     launch=_no_launch) == replay.EXIT_BAD_FILE
  assert "no file at" in capsys.readouterr().err
  not_rrd = tmp_path / "episode.rrd"
  not_rrd.write_bytes(b"\x00" * 64)
  assert replay.main([str(not_rrd)], launch=_no_launch) == replay.EXIT_BAD_FILE
  assert "not a readable Rerun .rrd recording" in capsys.readouterr().err


def test_replay_without_display_prints_instructions(rrd_path, monkeypatch,
                                                    capsys):
  monkeypatch.delenv("DISPLAY", raising=False)
  monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
  assert replay.main([str(rrd_path)], platform="linux",
                     launch=_no_launch) == 0
  out = capsys.readouterr().out
  assert "No display found" in out
  assert f"rerun {rrd_path.name}" in out
  assert "--serve-web" in out


def test_replay_with_display_opens_the_viewer(rrd_path, monkeypatch):
  monkeypatch.setenv("DISPLAY", ":0")
  commands = []

  def launch(command):
    commands.append(command)
    return 0

  assert replay.main([str(rrd_path)], platform="linux", launch=launch) == 0
  assert replay.main(["--web", str(rrd_path)], launch=launch) == 0
  exe = replay.rerun_executable()
  assert replay.main(["--web", "--port", "9190", "--grpc-port", "9977", str(rrd_path)],
                     launch=launch) == 0
  assert commands == [[exe, str(rrd_path)],
                      [exe, "--serve-web", "--web-viewer-port", "9090", "--port", "9876",
                       str(rrd_path)],
                      [exe, "--serve-web", "--web-viewer-port", "9190", "--port", "9977",
                       str(rrd_path)]]
  assert pathlib.Path(exe).is_file()


def test_ctrl_c_stops_the_served_web_viewer_cleanly(rrd_path, capsys):
  def served_until_ctrl_c(command):
    raise KeyboardInterrupt

  assert replay.main(["--web", str(rrd_path)], launch=served_until_ctrl_c) == replay.EXIT_OK
  assert "viewer stopped (Ctrl-C)" in capsys.readouterr().err


def test_a_taken_port_is_refused_naming_the_flag_that_frees_it(rrd_path, capsys):
  import socket
  with socket.socket() as taken:
    taken.bind(("127.0.0.1", 0))
    taken.listen()
    port = taken.getsockname()[1]
    assert replay.main(["--web", "--port", str(port), str(rrd_path)],
                       launch=_no_launch) == replay.EXIT_BAD_FILE
  err = capsys.readouterr().err
  assert f"port {port} is in use" in err and "pick a free one with --port" in err


VIEWER_HOST = """
import sys
from mjsoccer import replay
viewer = f"import time; open({sys.argv[1]!r}, 'w').write('up'); time.sleep(60)"
sys.exit(replay.run_viewer([sys.executable, "-c", viewer]))
"""


@pytest.mark.slow
def test_sigterm_ends_the_served_viewer_with_the_command(tmp_path):
  import os
  import signal
  import subprocess
  import sys
  import time
  marker = tmp_path / "child_up"
  host = subprocess.Popen([sys.executable, "-c", VIEWER_HOST, str(marker)], stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True)
  deadline = time.monotonic() + 60
  while not marker.exists() and time.monotonic() < deadline:
    time.sleep(0.1)
  assert marker.exists()
  children = subprocess.run(["pgrep", "-P", str(host.pid)], capture_output=True, text=True).stdout.split()
  assert len(children) == 1
  host.send_signal(signal.SIGTERM)
  assert host.wait(timeout=30) == 0
  assert "viewer stopped (SIGTERM)" in host.stderr.read()
  time.sleep(0.5)
  try:
    os.kill(int(children[0]), 0)
    alive = True
  except ProcessLookupError:
    alive = False
  assert not alive
