"""H.264 MP4 videos of episodes, written atomically through PyAV.

    with VideoWriter("episode.mp4", fps=30) as video:
      for frame in frames:
        video.append(frame)   # (H, W, 3) uint8 RGB, H and W even

The video goes to a temporary file beside `path`, which replaces `path` only
when the writer closes without an exception; on an exception the temporary file
is removed and `path` is left as it was.
"""

from __future__ import annotations

import os
import pathlib
import types
from collections.abc import Iterable

import av
import numpy as np

from mjsoccer import atomic
from mjsoccer.recording import frames as frames_lib

CODEC = "libx264"
PIXEL_FORMAT = "yuv420p"
CONTAINER_FORMAT = "mp4"
DEFAULT_FPS = 30
# x264 constant rate factor: 0 is lossless, 51 worst; 23 is x264's default.
# Lower than that because the robot view is small and its pixels matter.
DEFAULT_CRF = 20


temp_path_beside = atomic.temp_path_beside


def _check_codec(codec: str) -> None:
  try:
    av.codec.Codec(codec, "w")
  except av.codec.codec.UnknownCodecError as error:
    raise RuntimeError(
        f"video codec '{codec}' is not available in this PyAV build "
        f"(PyAV {av.__version__}); install the PyPI wheel (`pip install av`), "
        "whose bundled FFmpeg includes libx264") from error


class VideoWriter:
  """Context manager writing RGB frames to an H.264 MP4 file, atomically."""

  def __init__(self, path: str | os.PathLike[str], fps: int = DEFAULT_FPS, *,
               crf: int = DEFAULT_CRF) -> None:
    """Checks the arguments; the file is opened by `__enter__`.

    Args:
      path: the .mp4 file to write; its directory must exist.
      fps: frames per second, a positive integer.
      crf: x264 constant rate factor, 0 (lossless) to 51.
    """
    self.path = pathlib.Path(path)
    if int(fps) != fps or fps <= 0:
      raise ValueError(f"fps must be a positive integer; got {fps}")
    if not 0 <= crf <= 51:
      raise ValueError(f"crf must be in [0, 51]; got {crf}")
    if not self.path.parent.is_dir():
      raise FileNotFoundError(
          f"directory {self.path.parent} does not exist; create it before "
          f"writing {self.path.name}")
    _check_codec(CODEC)
    self.fps = int(fps)
    self.crf = crf
    self.frame_count = 0
    self._temp_path: pathlib.Path | None = None
    self._container = None
    self._stream = None

  def __enter__(self) -> VideoWriter:
    if self._temp_path is not None:
      raise RuntimeError(f"VideoWriter for {self.path} is already open")
    self._temp_path = temp_path_beside(self.path)
    try:
      self._container = av.open(str(self._temp_path), mode="w",
                                format=CONTAINER_FORMAT)
    except BaseException:
      self._temp_path.unlink(missing_ok=True)
      self._temp_path = None
      raise
    return self

  def append(self, frame: np.ndarray) -> None:
    """Encodes one (H, W, 3) uint8 RGB frame; all frames share one size."""
    if self._container is None:
      raise RuntimeError("VideoWriter is not open; use it as "
                         "`with VideoWriter(path) as video: video.append(...)`")
    frame = np.asarray(frame)
    if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
      raise ValueError(f"frame must be an (H, W, 3) uint8 RGB array; got shape "
                       f"{frame.shape} dtype {frame.dtype}")
    height, width = frame.shape[:2]
    if height % 2 or width % 2:
      raise ValueError(
          f"frame is {width}x{height}; {PIXEL_FORMAT} H.264 needs even width "
          "and height: pad it with mjsoccer.recording.frames.pad_to_even")
    if self._stream is None:
      self._stream = self._container.add_stream(CODEC, rate=self.fps)
      self._stream.width = width
      self._stream.height = height
      self._stream.pix_fmt = PIXEL_FORMAT
      # veryfast: a third of the default's encoding time, for a slightly larger file.
      self._stream.options = {"crf": str(self.crf), "preset": "veryfast"}
    elif (height, width) != (self._stream.height, self._stream.width):
      raise ValueError(
          f"frame {self.frame_count} is {width}x{height} but the video is "
          f"{self._stream.width}x{self._stream.height}; all frames of a video "
          "must share one size")
    video_frame = av.VideoFrame.from_ndarray(
        np.ascontiguousarray(frame), format="rgb24")
    self._container.mux(self._stream.encode(video_frame))
    self.frame_count += 1

  def __exit__(self, exc_type: type[BaseException] | None,
               exc: BaseException | None,
               traceback: types.TracebackType | None) -> None:
    temp_path, self._temp_path = self._temp_path, None
    container, self._container = self._container, None
    stream, self._stream = self._stream, None
    try:
      try:
        if exc_type is None:
          if stream is None:
            raise ValueError(f"no frames were appended to {self.path}; a "
                             "video needs at least one frame")
          container.mux(stream.encode(None))  # Flush the encoder.
      finally:
        container.close()
    except BaseException:
      temp_path.unlink(missing_ok=True)
      raise
    if exc_type is not None:
      temp_path.unlink(missing_ok=True)
      return
    os.replace(temp_path, self.path)


def write_episode_video(path: str | os.PathLike[str],
                        records: Iterable[frames_lib.StepRecord],
                        fps: int = DEFAULT_FPS, *,
                        height: int | None = None) -> int:
  """Writes one frame per record (`frames.video_frame`); returns the count.

  Each frame shows the overhead view (when the record has one) beside the
  robot's view with its segmentation overlaid, over a caption of step, state,
  action and reward. `height` is the views' height, by default the overhead's.
  """
  with VideoWriter(path, fps) as video:
    for record in records:
      video.append(frames_lib.video_frame(record, height))
  return video.frame_count
