"""Opens a recorded episode (.rrd) in the Rerun viewer.

    python -m mjsoccer.replay runs/shoot/episode_0012.rrd
    python -m mjsoccer.replay --web runs/shoot/episode_0012.rrd

The file is checked first (it must be a readable Rerun recording). Without a
display (Linux with neither DISPLAY nor WAYLAND_DISPLAY set) the native viewer
cannot open, so the command prints how to view the file instead and exits 0.
``--web`` serves the web viewer, which needs no display here, on ``--port``
(and Rerun's gRPC server on ``--grpc-port``); the viewer ends with the
command, on Ctrl-C or on any signal that ends it (SIGTERM, SIGHUP).
"""

from __future__ import annotations

import argparse
import os
import pathlib
import shutil
import signal
import socket
import subprocess
import sys
from collections.abc import Callable
from collections.abc import Mapping
from collections.abc import Sequence

import rerun as rr

from mjsoccer import cli
from mjsoccer.recording.rerun_episode import read_rrd_summary

DISPLAY_VARIABLES = ("DISPLAY", "WAYLAND_DISPLAY")
# Ports of `rerun --serve-web` (rerun-sdk 0.41 defaults).
WEB_VIEWER_PORT = 9090
GRPC_PORT = 9876
EXIT_OK = 0
EXIT_BAD_FILE = 2

Launcher = Callable[[list[str]], int]


def has_display(environ: Mapping[str, str], platform: str) -> bool:
  """Whether a native viewer window can open; only Linux can tell it cannot."""
  if not platform.startswith("linux"):
    return True
  return any(environ.get(name) for name in DISPLAY_VARIABLES)


def rerun_executable() -> str:
  """The `rerun` CLI bundled with rerun-sdk (else the one on PATH)."""
  try:
    import rerun_cli  # pylint: disable=import-outside-toplevel
    bundled = pathlib.Path(rerun_cli.__file__).parent / "rerun"
    if bundled.is_file():
      return str(bundled)
  except ImportError:
    pass
  found = shutil.which("rerun")
  if found is None:
    raise FileNotFoundError("no `rerun` executable found; install the viewer "
                            f"with `pip install rerun-sdk=={rr.__version__}`")
  return found


def viewing_instructions(path: pathlib.Path) -> str:
  """How to view `path` from a machine without a display."""
  web_url = (f"http://127.0.0.1:{WEB_VIEWER_PORT}"
             f"?url=rerun%2Bhttp%3A%2F%2Flocalhost%3A{GRPC_PORT}%2Fproxy")
  return "\n".join([
      "No display found (DISPLAY and WAYLAND_DISPLAY are unset), so the Rerun "
      "viewer was not started. To view the recording:",
      "",
      "  * on a machine with a display: copy the file there and run",
      f"      pip install rerun-sdk=={rr.__version__}",
      f"      rerun {path.name}",
      "",
      "  * in a browser, served from this machine:",
      f"      python -m mjsoccer.replay --web {path}",
      f"    (that is `rerun --serve-web {path}`); forward the ports if you are "
      "on ssh:",
      f"      ssh -L {WEB_VIEWER_PORT}:localhost:{WEB_VIEWER_PORT} "
      f"-L {GRPC_PORT}:localhost:{GRPC_PORT} <this host>",
      f"    and open {web_url}",
  ])


def _parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
  parser = cli.Parser(
      prog="python -m mjsoccer.replay", renders=False,
      description="Open a recorded mjsoccer episode (.rrd) in the Rerun "
                  "viewer.")
  parser.add_argument("file", type=pathlib.Path,
                      help="the .rrd recording, as written by "
                           "mjsoccer.recording.record_episode")
  parser.add_argument("--web", action="store_true",
                      help="serve the web viewer (`rerun --serve-web FILE`) "
                           "instead of opening a window; needs no display")
  parser.add_argument("--port", type=_port, default=WEB_VIEWER_PORT,
                      help=f"with --web: the web viewer's HTTP port (default: {WEB_VIEWER_PORT})")
  parser.add_argument("--grpc-port", type=_port, default=GRPC_PORT,
                      help=f"with --web: the port of Rerun's gRPC server, which the viewer "
                           f"reads the recording from (default: {GRPC_PORT})")
  return parser.parse_args(argv)


def _port(text: str) -> int:
  try:
    port = int(text)
  except ValueError:
    raise argparse.ArgumentTypeError(f"{text!r} is not a port number") from None
  if not 1 <= port <= 65535:
    raise argparse.ArgumentTypeError(f"{port} is not a port number; use 1-65535")
  return port


def port_in_use(port: int) -> bool:
  """Whether something on this machine already listens on ``port``."""
  with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
    probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
      probe.bind(("127.0.0.1", port))
    except OSError:
      return True
  return False


class _Stopped(Exception):
  """A signal that ends the command arrived."""


def run_viewer(command: list[str]) -> int:
  """Runs the viewer ``command`` until it exits, or until Ctrl-C or a signal
  that ends this command (SIGTERM, SIGHUP) ends it too: no viewer outlives
  the command, holding its ports."""
  def stop(signum, frame):
    raise _Stopped(signal.Signals(signum).name)
  previous = {s: signal.signal(s, stop) for s in (signal.SIGTERM, signal.SIGHUP)}
  child = None
  try:
    child = subprocess.Popen(command)
    return child.wait()
  except _Stopped as stopped:
    print(f"viewer stopped ({stopped})", file=sys.stderr)
    return EXIT_OK
  finally:
    for signum, handler in previous.items():
      signal.signal(signum, handler)
    if child is not None and child.poll() is None:
      child.terminate()
      try:
        child.wait(timeout=5)
      except subprocess.TimeoutExpired:
        child.kill()
        child.wait()


def main(argv: Sequence[str] | None = None, *,
         environ: Mapping[str, str] | None = None,
         platform: str | None = None,
         launch: Launcher = run_viewer) -> int:
  """Runs the command; returns the exit status.

  `environ`, `platform` and `launch` (runs a command line, returns its exit
  status) default to the process's own and exist for tests.
  """
  args = _parse_args(argv)
  environ = os.environ if environ is None else environ
  platform = sys.platform if platform is None else platform
  path: pathlib.Path = args.file
  try:
    summary = read_rrd_summary(path)
  except (FileNotFoundError, ValueError) as error:
    print(f"error: {error}", file=sys.stderr)
    return EXIT_BAD_FILE
  print(f"{path}: {len(summary['entity_paths'])} entities, "
        f"{summary['num_rows']} rows on timelines "
        f"{', '.join(summary['timelines']) or '(none)'}")
  if not summary["has_footer"]:
    print("warning: the file has no footer; its writer may not have finished",
          file=sys.stderr)
  command = ([rerun_executable(), "--serve-web", "--web-viewer-port", str(args.port),
              "--port", str(args.grpc_port), str(path)] if args.web
             else [rerun_executable(), str(path)])
  if not args.web and not has_display(environ, platform):
    print(viewing_instructions(path))
    return EXIT_OK
  if args.web:
    for flag, port in (("--port", args.port), ("--grpc-port", args.grpc_port)):
      if port_in_use(port):
        print(f"error: port {port} is in use (another viewer still serving?); stop it, or "
              f"pick a free one with {flag}", file=sys.stderr)
        return EXIT_BAD_FILE
  try:
    return launch(command)
  except KeyboardInterrupt:  # Ctrl-C is how a served viewer is stopped.
    print("viewer stopped (Ctrl-C)", file=sys.stderr)
    return EXIT_OK


if __name__ == "__main__":
  sys.exit(main())
