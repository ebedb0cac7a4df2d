"""Camera frames for the real robot, and how a lost camera is noticed.

* `FrameSource`: anything the control loop reads frames from. `OpenCVSource`
  is a camera index, a video file or a stream URL through OpenCV;
  `SyntheticSource` plays frames from a function (tests, dry runs); the
  emulator's simulated camera (`emulator.EmulatorCamera`) is a third.
* `Camera`: wraps a source for perception. It converts each frame to RGB at
  the perception's size (``INTER_AREA``) and watches for trouble:

  ============  ===============================================  =========
  trouble       detected when                                    counts as
  ============  ===============================================  =========
  dropped       the source's read fails                          a failure
  black         mean brightness below `CameraConfig.black_level`  a failure
  lost camera   `max_failures` failures in a row, no good frame  lost
                for `lost_timeout_s`, or a video file ended
  ============  ===============================================  =========

  A lost camera raises `CameraLostError`, unless ``wait_for_camera``: then the
  camera reports that it is waiting (``report``), reopens the source now and
  then, and returns the next good frame once there is one.

A read on a network stream is bounded by OpenCV's FFmpeg read timeout
(`STREAM_TIMEOUT_MS`); a local camera's read fails when it is unplugged.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable
from typing import Protocol

import cv2
import numpy as np

from mjsoccer.perception.pipeline import DEFAULT_IMAGE_HEIGHT
from mjsoccer.perception.pipeline import DEFAULT_IMAGE_WIDTH

RGB_CHANNELS = 3
MAX_PLAUSIBLE_FPS = 1000.0  # Above this a backend's reported rate is junk.
STREAM_TIMEOUT_MS = 2000  # FFmpeg open/read timeout of stream URLs.
FAILED_READ_BACKOFF_S = 0.005  # Pause after an instant failed read (no spin).
LIST_CAMERAS_HINT = ("list cameras with `v4l2-ctl --list-devices` or "
                     "`ls /dev/video*` (Linux), or try indices 0, 1, 2")
URL_MARKER = "://"


class CameraError(RuntimeError):
  """Base class of the camera errors."""


class CameraOpenError(CameraError):
  """The camera, file or stream could not be opened."""


class CameraLostError(CameraError):
  """The camera stopped delivering usable frames."""


class ReadCancelled(CameraError):
  """A read waiting for a lost camera was cancelled (the run is stopping)."""


class FrameSource(Protocol):
  """Where frames come from.

  ``read`` returns an (H, W, 3) uint8 RGB frame of any size, or None when a
  read fails (a dropped frame). ``paced`` sources wait for the next frame in
  ``read`` (a live camera); unpaced ones return at once (a file), and the loop
  paces them at ``fps``. ``ended`` is True once no frame can ever come (a
  file at its end). ``reopen`` tries to open the source again; it returns
  whether it did.
  """

  description: str
  fps: float | None
  paced: bool

  @property
  def ended(self) -> bool:
    ...

  def read(self) -> np.ndarray | None:
    ...

  def reopen(self) -> bool:
    ...

  def close(self) -> None:
    ...


def to_rgb(frame_bgr: np.ndarray) -> np.ndarray:
  """An OpenCV frame (BGR, grey or BGRA) as RGB."""
  if frame_bgr.ndim == 2:
    return cv2.cvtColor(frame_bgr, cv2.COLOR_GRAY2RGB)
  if frame_bgr.shape[2] == 4:
    return cv2.cvtColor(frame_bgr, cv2.COLOR_BGRA2RGB)
  return cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2RGB)


def parse_source(spec: str | int) -> str | int:
  """A camera index (``"0"`` or 0), a stream URL, or a video file path."""
  if isinstance(spec, int):
    return spec
  text = str(spec).strip()
  if text.isdigit():
    return int(text)
  return text


class OpenCVSource:
  """A camera index, a video file or a stream URL read by `cv2.VideoCapture`.

  Args:
    spec: camera index (``0`` or ``"0"``), URL (``http://host/video.mjpg``,
      ``rtsp://...``) or video file path.
    capture_factory: opens a capture (``cv2.VideoCapture``'s signature);
      injectable for tests.
  """

  def __init__(self, spec: str | int,
               capture_factory: Callable[..., cv2.VideoCapture] = cv2.VideoCapture):
    self._target = parse_source(spec)
    self._factory = capture_factory
    self.is_camera = isinstance(self._target, int)
    self.is_stream = not self.is_camera and URL_MARKER in self._target
    self.is_file = not (self.is_camera or self.is_stream)
    kind = ("camera index" if self.is_camera else
            "stream" if self.is_stream else "video file")
    self.description = f"{kind} {self._target!r}"
    self.paced = not self.is_file
    self._frames_read = 0
    self._ended = False
    if self.is_file and not os.path.isfile(self._target):
      raise CameraOpenError(
          f"video file {self._target!r} does not exist; check the path, or "
          f"give a camera index (0, 1, ...) or a stream URL; {LIST_CAMERAS_HINT}")
    self._capture = self._open()
    if self._capture is None:
      raise CameraOpenError(self._open_failure())
    fps = self._capture.get(cv2.CAP_PROP_FPS)
    self.fps = (float(fps) if math.isfinite(fps) and 0 < fps < MAX_PLAUSIBLE_FPS
                else None)
    frame_count = self._capture.get(cv2.CAP_PROP_FRAME_COUNT)
    self.frame_count = (int(frame_count) if self.is_file and frame_count > 0
                        else None)

  def _open(self) -> cv2.VideoCapture | None:
    # OpenCV's own warnings on a failed open would come before, and say less
    # than, the error this class raises (`_open_failure`): silenced meanwhile.
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    try:
      if self.is_stream:
        capture = self._factory(self._target, cv2.CAP_FFMPEG, [
            cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, STREAM_TIMEOUT_MS,
            cv2.CAP_PROP_READ_TIMEOUT_MSEC, STREAM_TIMEOUT_MS])
      else:
        capture = self._factory(self._target)
    finally:
      cv2.utils.logging.setLogLevel(level)
    if not capture.isOpened():
      capture.release()
      return None
    if self.is_camera:
      capture.set(cv2.CAP_PROP_BUFFERSIZE, 1)  # The newest frame, not a stale one.
    return capture

  def _open_failure(self) -> str:
    if self.is_camera:
      return (f"could not open camera index {self._target}: no such camera, "
              f"or another program holds it; {LIST_CAMERAS_HINT}")
    if self.is_stream:
      return (f"could not open stream {self._target!r} within "
              f"{STREAM_TIMEOUT_MS / 1000:g} s: check the URL, that the "
              "camera or emulator serves it (try it in a browser or `ffplay`), "
              "and the network")
    return (f"OpenCV cannot read video file {self._target!r}: not a video, "
            "or a codec this OpenCV build lacks (try an MJPG .avi or an mp4v "
            ".mp4)")

  @property
  def ended(self) -> bool:
    return self._ended

  @property
  def frames_read(self) -> int:
    return self._frames_read

  def read(self) -> np.ndarray | None:
    if self._capture is None:
      return None
    ok, frame = self._capture.read()
    if not ok or frame is None:
      if self.is_file:
        # A file that fails to read is over: VideoCapture cannot skip a bad
        # frame, and the frame count is only a hint for some containers.
        self._ended = True
      return None
    self._frames_read += 1
    return to_rgb(frame)

  def reopen(self) -> bool:
    if self.is_file:
      return False  # A file that ended does not come back.
    self.close()
    self._capture = self._open()
    return self._capture is not None

  def close(self) -> None:
    if self._capture is not None:
      self._capture.release()
      self._capture = None


class SyntheticSource:
  """Frames from ``make_frame(index)``: an array, or None for a dropped frame.

  The source ends after ``n_frames`` frames (None: never). It is paced when
  ``paced`` (a read returns at once; the loop does not sleep), else the loop
  paces it at ``fps``.
  """

  def __init__(self, make_frame: Callable[[int], np.ndarray | None], *,
               n_frames: int | None = None, fps: float | None = 30.0,
               paced: bool = True, description: str = "synthetic frames"):
    self._make_frame = make_frame
    self._n_frames = n_frames
    self._index = 0
    self.fps = fps
    self.paced = paced
    self.description = description

  @property
  def ended(self) -> bool:
    return self._n_frames is not None and self._index >= self._n_frames

  def read(self) -> np.ndarray | None:
    if self.ended:
      return None
    frame = self._make_frame(self._index)
    self._index += 1
    return frame

  def reopen(self) -> bool:
    return False

  def close(self) -> None:
    pass


@dataclasses.dataclass(frozen=True)
class CameraConfig:
  """How frames are prepared for perception and when the camera is lost."""

  width: int = DEFAULT_IMAGE_WIDTH
  """Perception image width; frames are resized to it (``INTER_AREA``)."""
  height: int = DEFAULT_IMAGE_HEIGHT
  """Perception image height."""
  black_level: float = 8.0
  """A frame whose mean brightness (0-255) is below this is black: a lens
  cap, or a video receiver that lost the transmitter (the paper's UHF link)."""
  max_failures: int = 15
  """This many dropped or black frames in a row lose the camera (0.5 s at
  30 fps)."""
  lost_timeout_s: float = 1.0
  """No good frame for this long loses the camera, however few reads failed."""
  wait_for_camera: bool = False
  """On loss, wait for the camera to come back instead of raising."""
  retry_interval_s: float = 0.5
  """While waiting: pause between attempts to reopen the source."""
  report_interval_s: float = 2.0
  """While waiting: how often ``on_waiting`` is called again."""

  def __post_init__(self):
    for name in ("width", "height", "max_failures"):
      value = getattr(self, name)
      if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"CameraConfig.{name}={value!r} must be a positive "
                         "integer")
    for name in ("lost_timeout_s", "retry_interval_s", "report_interval_s"):
      if not getattr(self, name) > 0:
        raise ValueError(f"CameraConfig.{name}={getattr(self, name)!r} must "
                         "be > 0 seconds")
    if not 0 <= self.black_level < 255:
      raise ValueError(f"CameraConfig.black_level={self.black_level!r} must "
                       "be in [0, 255) (mean brightness of a black frame)")


@dataclasses.dataclass(frozen=True)
class Frame:
  """One good frame, ready for perception."""

  image: np.ndarray
  """(height, width, 3) uint8 RGB at `CameraConfig`'s size."""
  index: int
  """Good frames delivered before this one."""
  received_s: float
  """Clock time at which the source returned it (before conversion)."""


@dataclasses.dataclass
class CameraStats:
  """What the camera has delivered so far."""

  good: int = 0
  dropped: int = 0
  black: int = 0
  losses: int = 0
  """Times the camera was lost (each raised, or was waited for)."""


class Camera:
  """Reads good frames at the perception's size from a `FrameSource`.

  Args:
    source: where frames come from; closed by `close`.
    config: size and loss detection.
    clock: monotonic seconds; injectable for tests.
    sleep: pauses between retries; injectable for tests.
    report: called with a message when the camera is lost and
      ``wait_for_camera`` is set, every ``report_interval_s`` while it stays
      lost, and once when it is back (the run loop stops the motors there).
    cancel: polled while waiting; True raises `ReadCancelled`.
  """

  def __init__(self, source: FrameSource, config: CameraConfig = CameraConfig(),
               *, clock: Callable[[], float] = time.monotonic,
               sleep: Callable[[float], None] = time.sleep,
               report: Callable[[str], None] | None = None,
               cancel: Callable[[], bool] | None = None):
    self.source = source
    self.config = config
    self.stats = CameraStats()
    self._clock = clock
    self._sleep = sleep
    self._report = report or (lambda message: None)
    self._cancel = cancel or (lambda: False)
    self._failures = 0
    self._last_good_s = clock()
    self._waiting = False
    self._next_report_s = 0.0

  @property
  def waiting(self) -> bool:
    """Whether the camera is lost and being waited for."""
    return self._waiting

  def read(self) -> Frame:
    """The next good frame; raises `CameraLostError` if the camera is lost."""
    while True:
      start = self._clock()
      raw = self.source.read()
      received = self._clock()
      if raw is not None:
        image = self._prepare(raw)
        if float(image.mean()) >= self.config.black_level:
          return self._good(image, received)
        self.stats.black += 1
      else:
        self.stats.dropped += 1
      self._failures += 1
      reason = self._lost_reason(received, raw is None)
      if reason is not None:
        self._lost(reason)
      elif raw is None and received - start < FAILED_READ_BACKOFF_S:
        self._sleep(FAILED_READ_BACKOFF_S)

  def _good(self, image: np.ndarray, received: float) -> Frame:
    if self._waiting:
      self._waiting = False
      self._report(f"camera is back: {self.source.description}")
    self._failures = 0
    self._last_good_s = received
    frame = Frame(image, self.stats.good, received)
    self.stats.good += 1
    return frame

  def _prepare(self, raw: np.ndarray) -> np.ndarray:
    if (not isinstance(raw, np.ndarray) or raw.dtype != np.uint8
        or raw.ndim != 3 or raw.shape[2] != RGB_CHANNELS):
      raise CameraError(
          f"{self.source.description} gave a frame of "
          f"{getattr(raw, 'dtype', type(raw).__name__)} "
          f"{getattr(raw, 'shape', '')}; a FrameSource must return (H, W, 3) "
          "uint8 RGB arrays")
    size = (self.config.width, self.config.height)
    if (raw.shape[1], raw.shape[0]) != size:
      raw = cv2.resize(raw, size, interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(raw)

  def _lost_reason(self, now: float, dropped: bool) -> str | None:
    config = self.config
    if self.source.ended:
      return (f"ended after {self.stats.good} good frames (a video file has no "
              "more frames)")
    if self._failures >= config.max_failures:
      kind = "failed reads" if dropped else "dropped or black frames"
      return (f"gave {self._failures} {kind} in a row ({self.stats.dropped} "
              f"dropped and {self.stats.black} black so far)")
    if now - self._last_good_s >= config.lost_timeout_s:
      return (f"gave no good frame for {now - self._last_good_s:.2f} s "
              f"(timeout {config.lost_timeout_s:g} s)")
    return None

  def _lost(self, reason: str) -> None:
    """Raises, or (waiting) reports, pauses and reopens the source."""
    config = self.config
    if not self._waiting:
      self.stats.losses += 1
    if not config.wait_for_camera:
      raise CameraLostError(
          f"camera lost: {self.source.description} {reason}. The motors "
          "are stopped; check the camera's cable, power and lens (or the "
          "video receiver), then restart; pass --wait-for-camera to wait "
          "for it instead")
    now = self._clock()
    if not self._waiting or now >= self._next_report_s:
      self._report(f"camera lost: {self.source.description} {reason}; motors "
                   "stopped, waiting for the camera to come back (Ctrl-C to "
                   "quit)")
      self._next_report_s = now + config.report_interval_s
    self._waiting = True
    if self._cancel():
      raise ReadCancelled(f"stopped waiting for {self.source.description}")
    self._sleep(config.retry_interval_s)
    if self._cancel():
      raise ReadCancelled(f"stopped waiting for {self.source.description}")
    if not self.source.ended:
      self.source.reopen()
    self._failures = 0
    self._last_good_s = self._clock()

  def close(self) -> None:
    self.source.close()
