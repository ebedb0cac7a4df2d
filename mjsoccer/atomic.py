"""Atomic file writes: a reader sees the old file or the new one, never half.

Data goes to a hidden temporary file in the target's own folder (so the final
rename stays on one file system), is flushed to disk, and is then renamed over
the target with `os.replace`. On any error the temporary file is removed and
the target is untouched.
"""

from __future__ import annotations

import os
import pathlib
import tempfile
import uuid

FILE_MODE = 0o644


def temp_path_beside(path: os.PathLike | str) -> pathlib.Path:
  """A fresh hidden file name in `path`'s folder, for writers that need a path."""
  path = pathlib.Path(path)
  return path.with_name(f".{path.name}.{uuid.uuid4().hex[:12]}.tmp")


def write_bytes(path: os.PathLike | str, data: bytes, *, make_parents: bool = True
                ) -> pathlib.Path:
  """Writes `data` to `path` atomically; returns the path."""
  path = pathlib.Path(path)
  if make_parents:
    path.parent.mkdir(parents=True, exist_ok=True)
  handle, temp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
  try:
    with os.fdopen(handle, "wb") as file:
      file.write(data)
      file.flush()
      os.fsync(file.fileno())
    os.chmod(temp, FILE_MODE)  # mkstemp makes 0600 files; results are for sharing.
    os.replace(temp, path)
  except BaseException:
    pathlib.Path(temp).unlink(missing_ok=True)
    raise
  return path
