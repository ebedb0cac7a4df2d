"""The emulator's camera as an MJPEG stream over HTTP, as a webcam server
serves one: ``run --camera http://.../camera.mjpg`` reads it like a real
camera (real time only)."""

from __future__ import annotations

import http.server
import threading
from typing import Protocol

import cv2
import numpy as np

STREAM_PATH = "/camera.mjpg"
JPEG_QUALITY = 95
BOUNDARY = "mjsoccerframe"
FRAME_TIMEOUT_S = 0.5  # Real time: a read waits this long for a new frame.


class Frames(Protocol):
  """What the stream serves from (a `RobotEmulator`)."""

  @property
  def closed(self) -> bool: ...

  def newest_frame(self, after_seq: int, timeout_s: float) -> tuple[np.ndarray | None, int]:
    """The newest frame after ``after_seq`` and its number (None after the timeout)."""


class CameraStream:
  """Serves the emulator's camera as MJPEG over HTTP (real time only)."""

  def __init__(self, emulator: Frames, port: int = 0,
               host: str = "127.0.0.1"):
    emulator_ref = emulator

    class Handler(http.server.BaseHTTPRequestHandler):

      def do_GET(self):  # pylint: disable=invalid-name
        if self.path != STREAM_PATH:
          self.send_error(404, f"the camera is at {STREAM_PATH}")
          return
        self.send_response(200)
        self.send_header("Content-Type",
                         f"multipart/x-mixed-replace; boundary={BOUNDARY}")
        self.end_headers()
        seq = 0
        try:
          while not emulator_ref.closed:
            frame, seq = emulator_ref.newest_frame(seq, FRAME_TIMEOUT_S)
            if frame is None:
              continue
            ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(frame, cv2.COLOR_RGB2BGR),
                                    [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
            if not ok:
              continue
            self.wfile.write(
                f"--{BOUNDARY}\r\nContent-Type: image/jpeg\r\n"
                f"Content-Length: {len(jpeg)}\r\n\r\n".encode() + jpeg.tobytes()
                + b"\r\n")
        except (BrokenPipeError, ConnectionResetError):
          pass

      def log_message(self, *args):  # Quiet.
        pass

    self._server = http.server.ThreadingHTTPServer((host, port), Handler)
    self._server.daemon_threads = True
    self.url = (f"http://{host}:{self._server.server_address[1]}"
                f"{STREAM_PATH}")
    self._thread = threading.Thread(target=self._server.serve_forever,
                                    name="CameraStream", daemon=True)
    self._thread.start()

  def close(self) -> None:
    self._server.shutdown()
    self._server.server_close()
    self._thread.join()
