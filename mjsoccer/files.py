"""Atomic writes, the run folder's lock, and small JSON helpers.

Every result file is written to a temporary file in its own folder and then
renamed over the target, so a killed run leaves either the old file or the
new one, never half of one.
"""

from __future__ import annotations

import fcntl
import hashlib
import io
import json
import os
import pathlib

import numpy as np

from mjsoccer import atomic

write_bytes_atomic = atomic.write_bytes


def json_text(value) -> str:
  """``value`` as the JSON text `write_json_atomic` writes (numpy values as plain ones)."""
  return json.dumps(value, indent=2, default=_plain)


def write_json_atomic(path, value) -> pathlib.Path:
  return write_bytes_atomic(path, (json_text(value) + "\n").encode())


def read_json(path):
  with open(path) as file:
    return json.load(file)


def check_resumable(path, current: dict, may_differ, what: str,
                    defaults: dict | None = None) -> None:
  """Refuses to resume a folder whose saved arguments (``path``) differ from
  ``current`` outside ``may_differ``; saves ``current`` in a new folder.

  ``what`` names the folder's content in the error ("a run", "a sweep").
  ``defaults`` (the arguments' defaults, as JSON) stand in for the fields a
  folder written before they existed lacks: it ran with their default.
  """
  path = pathlib.Path(path)
  if not path.exists():
    write_json_atomic(path, current)
    return
  saved = read_json(path)
  saved = {k: v for k, v in (defaults or {}).items() if k in current} | saved
  differing = sorted(k for k in set(saved) | set(current)
                     if k not in may_differ and saved.get(k) != current.get(k))
  if differing:
    details = ", ".join(f"{k}: {saved.get(k)!r} -> {current.get(k)!r}" for k in differing)
    raise ValueError(f"{path.parent} holds {what} with other arguments ({details}); rerun "
                     "with the same arguments to resume it, or choose another --out")


def arguments_digest(values: dict, may_differ) -> str:
  """8 hex digits naming ``values`` (a command's arguments as JSON) apart from
  the fields in ``may_differ``: the same arguments give the same default
  folder, so the same command finds its run again."""
  kept = {k: v for k, v in values.items() if k not in may_differ}
  return hashlib.sha256(json.dumps(kept, sort_keys=True).encode("utf-8")).hexdigest()[:8]


def json_entry(value) -> np.ndarray:
  """``value`` as JSON text in an array, to be saved inside an npz beside the
  arrays it describes, so that one atomic file holds both."""
  return np.array(json_text(value))


def read_json_entry(saved, key: str, fallback):
  """The JSON value `json_entry` saved as ``saved[key]`` (an opened npz); the
  JSON file ``fallback`` where the npz lacks it (written by an older version)."""
  return json.loads(str(saved[key])) if key in saved.files else read_json(fallback)


def write_npz_atomic(path, **arrays) -> pathlib.Path:
  buffer = io.BytesIO()
  np.savez(buffer, **arrays)
  return write_bytes_atomic(path, buffer.getvalue())


def _plain(value):
  if isinstance(value, np.generic):
    return value.item()
  if isinstance(value, np.ndarray):
    return value.tolist()
  if isinstance(value, pathlib.Path):
    return str(value)
  raise TypeError(f"cannot write {type(value).__name__} as JSON")


def check_folder(folder) -> None:
  """Refuses, naming the fix, a run folder that is a file or lies under one."""
  folder = pathlib.Path(folder)
  for path in (folder, *folder.parents):
    if path.exists() and not path.is_dir():
      where = "is a file" if path == folder else f"lies under {str(path)!r}, which is a file"
      raise ValueError(f"--out {str(folder)!r} {where}; choose a folder (new or a run's own)")
    if path.is_dir():
      if not os.access(path, os.W_OK):
        raise ValueError(f"--out {str(folder)!r}: cannot write in {str(path)!r}; choose "
                         "a folder you may write to")
      return


class RunLock:
  """An exclusive lock on a run folder, released even if the process is killed."""

  def __init__(self, folder):
    self._path = pathlib.Path(folder) / ".lock"
    self._file = None

  def __enter__(self):
    check_folder(self._path.parent)
    self._path.parent.mkdir(parents=True, exist_ok=True)
    self._file = open(self._path, "a+")
    try:
      fcntl.flock(self._file, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
      self._file.close()
      raise RuntimeError(
          f"another training run is using {self._path.parent}; wait for it to finish "
          "or choose another --out") from None
    return self

  def __exit__(self, *exc):
    fcntl.flock(self._file, fcntl.LOCK_UN)
    self._file.close()
