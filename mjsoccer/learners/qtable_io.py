"""Saving and loading Q-tables as self-describing ``.npz`` files.

A file holds two arrays: ``values``, the float64 ``(n_states, 9)`` table, and
``metadata``, a JSON string::

  {"format": "mjsoccer-qtable", "format_version": 1,
   "state_space": {"name": "g", "n_states": 319, "n_actions": 9,
                   "layout": "mjsoccer-states-v1"},
   "hyperparameters": {...}, "seed": 0, "package_version": "0.1.0",
   "extra": {...}}

A learned table may also hold ``visits``: int64 counts, shaped like
``values``, of the real held actions that updated each (state, action) pair
while it learned (replays and planning not counted); the scale report
(`mjsoccer.learners.scales`) reads a table over the states it visited.

A W-table (W-learning's per-state weights, Humphrys 1996) is the same file
with ``"kind": "w"`` and one column, ``(n_states, 1)``; a file without
``kind`` is a Q-table (``"q"``, 9 columns).

A memory design's table names its space ``"<space>@<design>"`` (``"g@clock"``:
S^g x the design's values, `mjsoccer.perception.memory`), so its loader knows
the design. ``layout`` names the state indexing of `mjsoccer.perception.states`; bump
`STATE_LAYOUT_VERSION` whenever that indexing changes so that old tables are
refused instead of being read with the wrong meaning.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import io
import json
import os
import pathlib
import zipfile
import zlib
from typing import Any

import numpy as np

from mjsoccer import atomic
from mjsoccer.learners.q_learning import N_ACTIONS
from mjsoccer.perception import memory

FORMAT_NAME = "mjsoccer-qtable"
FORMAT_VERSION = 1
STATE_LAYOUT_VERSION = "mjsoccer-states-v1"
VALUES_KEY = "values"
METADATA_KEY = "metadata"
VISITS_KEY = "visits"
_UNKNOWN_VERSION = "unknown"
_METADATA_KEYS = ("format", "format_version", "state_space", "hyperparameters",
                  "seed", "package_version", "extra")
KIND_Q = "q"  # Action values: 9 columns.
KIND_W = "w"  # W-learning's weight of a state: 1 column.
COLUMNS = {KIND_Q: N_ACTIONS, KIND_W: 1}


class QTableError(ValueError):
  """A Q-table file cannot be saved or loaded."""


class QTableNotFoundError(QTableError, FileNotFoundError):
  """The file does not exist."""


class QTableCorruptError(QTableError):
  """The file is not a readable ``.npz`` archive (truncated, not a zip...)."""


class QTableMissingArrayError(QTableCorruptError):
  """The archive lacks the ``values`` or ``metadata`` array."""


class QTableMetadataError(QTableError):
  """The metadata is not valid JSON or lacks a field."""


class QTableShapeError(QTableError):
  """The table's shape does not match its state space and 9 actions."""


class QTableDTypeError(QTableError):
  """The table is not float64."""


class QTableNonFiniteError(QTableError):
  """The table holds NaN or infinite values."""


class QTableSpaceError(QTableError):
  """The table is for another state space or state layout."""


@dataclasses.dataclass(frozen=True)
class LoadedQTable:
  """A validated Q-table and the metadata it was saved with."""
  values: np.ndarray
  metadata: dict[str, Any]
  visits: np.ndarray | None = None
  """(n_states, columns) int64 counts of the real updates of each pair while
  the table learned; None for a table saved without them."""

  @property
  def space(self) -> str:
    """State space name: "g", "r" or "c"."""
    return self.metadata["state_space"]["name"]

  @property
  def kind(self) -> str:
    """"q" (a Q-table) or "w" (a W-table)."""
    return self.metadata.get("kind", KIND_Q)

  @property
  def hyperparameters(self) -> dict[str, Any]:
    return self.metadata["hyperparameters"]

  @property
  def seed(self) -> int | None:
    return self.metadata["seed"]


def package_version() -> str:
  """Installed mjsoccer version, or "unknown" when not installed."""
  try:
    return importlib.metadata.version("mjsoccer")
  except importlib.metadata.PackageNotFoundError:
    return _UNKNOWN_VERSION


def _check_space(space: str, where: str) -> int:
  try:
    return memory.space_size(space)
  except ValueError as error:
    raise QTableSpaceError(f"{where}: {error} (a memory design's space is "
                           f"'<space>@<design>', e.g. 'g@clock')") from None


def _check_kind(kind: str, where: str) -> int:
  if kind not in COLUMNS:
    raise QTableMetadataError(f"{where}: unknown table kind {kind!r}; choose one of: "
                              f"{', '.join(COLUMNS)}")
  return COLUMNS[kind]


def _columns(kind: str, space: str) -> int:
  """A table's columns: a Q-table's are its space's actions (9, or 18 for a
  design whose action also sets a memory bit), a W-table's one."""
  return memory.space_actions(space) if kind == KIND_Q else COLUMNS[kind]


def _check_values(values: Any, space: str, where: str, kind: str = KIND_Q) -> None:
  if not isinstance(values, np.ndarray) or values.dtype != np.float64:
    raise QTableDTypeError(
        f"{where}: Q-table dtype is {getattr(values, 'dtype', type(values))}, "
        "expected float64; tables are learned in float64, so re-save the "
        "original (do not cast from a lower precision)")
  expected = (memory.space_size(space), _columns(kind, space))
  if values.shape != expected:
    raise QTableShapeError(
        f"{where}: {kind.upper()}-table has shape {values.shape}, but space {space!r} has "
        f"shape {expected} (n_states, {'n_actions' if kind == KIND_Q else 'one W'}); "
        "check that the table and the space name belong together")
  if not np.isfinite(values).all():
    bad = int(np.size(values) - np.isfinite(values).sum())
    raise QTableNonFiniteError(
        f"{where}: Q-table holds {bad} NaN/infinite values; learning "
        "diverged or the file was damaged; retrain (check alpha and gamma)")


def _json_default(value: Any) -> Any:
  if isinstance(value, np.generic):
    return value.item()
  if dataclasses.is_dataclass(value) and not isinstance(value, type):
    return dataclasses.asdict(value)
  raise TypeError(f"{type(value).__name__} {value!r} is not JSON-serialisable; "
                  "pass numbers, strings, lists, dicts or dataclasses")


def save_qtable(path: str | os.PathLike, values: np.ndarray, *, space: str,
                hyperparameters: dict[str, Any], seed: int | None,
                extra: dict[str, Any] | None = None, kind: str = KIND_Q,
                visits: np.ndarray | None = None) -> pathlib.Path:
  """Atomically writes ``values`` and its metadata to the ``.npz`` ``path``.

  ``kind`` is "q" for a (n_states, 9) Q-table, "w" for a (n_states, 1) W-table.
  ``visits``, where given, are the learner's counts of real updates per pair
  (non-negative integers shaped like ``values``).
  ``hyperparameters`` and ``extra`` must be JSON-serialisable (numpy scalars
  and dataclasses are converted). The file is written to a temporary file in
  the same directory and renamed over ``path``, so readers never see a partial
  file. Returns the path written.
  """
  path = pathlib.Path(path)
  where = f"cannot save Q-table {str(path)!r}"
  _check_space(space, where)
  _check_kind(kind, where)
  _check_values(values, space, where, kind)
  if visits is not None:
    visits = _checked_visits(visits, values.shape, where)
  if seed is not None and (isinstance(seed, bool) or
                           not isinstance(seed, (int, np.integer))):
    raise QTableMetadataError(f"{where}: seed {seed!r} must be an int or None")
  if not path.parent.is_dir():
    raise QTableNotFoundError(f"{where}: directory {str(path.parent)!r} does "
                              "not exist; create it first")
  metadata = {
      "format": FORMAT_NAME,
      "format_version": FORMAT_VERSION,
      "state_space": {"name": space, "n_states": int(values.shape[0]),
                      "n_actions": _columns(kind, space), "layout": STATE_LAYOUT_VERSION},
      "hyperparameters": dict(hyperparameters),
      "seed": None if seed is None else int(seed),
      "package_version": package_version(),
      "extra": dict(extra) if extra is not None else {},
  }
  if kind != KIND_Q:
    metadata["kind"] = kind
  try:
    metadata_json = json.dumps(metadata, default=_json_default, sort_keys=True,
                               allow_nan=False)
  except (TypeError, ValueError) as error:
    raise QTableMetadataError(
        f"{where}: metadata is not JSON: {error}") from None

  buffer = io.BytesIO()
  arrays = {VALUES_KEY: values, METADATA_KEY: np.array(metadata_json)}
  if visits is not None:
    arrays[VISITS_KEY] = visits
  np.savez(buffer, **arrays)
  return atomic.write_bytes(path, buffer.getvalue(), make_parents=False)


def _checked_visits(visits: Any, shape: tuple[int, ...], where: str) -> np.ndarray:
  """Visit counts as int64, if they are non-negative integers of ``shape``."""
  visits = np.asarray(visits)
  if visits.shape != shape or not np.issubdtype(visits.dtype, np.integer) or (
      visits.size and visits.min() < 0):
    raise QTableShapeError(
        f"{where}: visits must be non-negative integers of the table's shape {shape}, got "
        f"{visits.dtype} {visits.shape}; pass the learner's counts (or None)")
  return visits.astype(np.int64)


def _read_arrays(path: pathlib.Path, where: str) -> tuple[np.ndarray, str, np.ndarray | None]:
  fix = "re-save it with save_qtable or retrain"
  try:
    archive = np.load(path, allow_pickle=False)
    if not isinstance(archive, np.lib.npyio.NpzFile):
      raise QTableCorruptError(f"{where}: a bare .npy array, not an .npz "
                               f"archive with metadata; {fix}")
    with archive:
      for key in (VALUES_KEY, METADATA_KEY):
        if key not in archive.files:
          raise QTableMissingArrayError(
              f"{where}: the archive has no {key!r} array (it has "
              f"{sorted(archive.files)}); it was not written by save_qtable; "
              f"{fix}")
      values = archive[VALUES_KEY]
      metadata = archive[METADATA_KEY]
      visits = archive[VISITS_KEY] if VISITS_KEY in archive.files else None
  except QTableError:
    raise
  except (zipfile.BadZipFile, zlib.error, EOFError, OSError,
          ValueError) as error:
    raise QTableCorruptError(
        f"{where}: not a readable .npz archive (truncated or not a "
        f"Q-table file: {error}); {fix}") from None
  if metadata.shape != () or metadata.dtype.kind != "U":
    raise QTableMetadataError(f"{where}: 'metadata' must be a JSON string, "
                              f"got {metadata.dtype} {metadata.shape}; {fix}")
  return values, str(metadata[()]), visits


def _parse_metadata(text: str, where: str) -> dict[str, Any]:
  fix = "re-save the table with save_qtable"
  try:
    metadata = json.loads(text)
  except json.JSONDecodeError as error:
    raise QTableMetadataError(f"{where}: metadata is not valid JSON "
                              f"({error}); {fix}") from None
  if not isinstance(metadata, dict):
    raise QTableMetadataError(f"{where}: metadata must be a JSON object; {fix}")
  missing = [key for key in _METADATA_KEYS if key not in metadata]
  if missing:
    raise QTableMetadataError(f"{where}: metadata lacks {missing}; {fix}")
  if metadata["format"] != FORMAT_NAME:
    raise QTableMetadataError(f"{where}: format {metadata['format']!r} is not "
                              f"{FORMAT_NAME!r}; {fix}")
  if metadata["format_version"] != FORMAT_VERSION:
    raise QTableMetadataError(
        f"{where}: format version {metadata['format_version']!r} is not "
        f"supported (this mjsoccer reads version {FORMAT_VERSION}); load it "
        "with the mjsoccer version that wrote it and re-save")
  space = metadata["state_space"]
  if not isinstance(space, dict) or any(
      key not in space for key in ("name", "n_states", "n_actions", "layout")):
    raise QTableMetadataError(f"{where}: metadata 'state_space' must have "
                              f"name, n_states, n_actions and layout; {fix}")
  seed = metadata["seed"]
  if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
    raise QTableMetadataError(f"{where}: seed {seed!r} must be an int or "
                              f"null; {fix}")
  if not isinstance(metadata["hyperparameters"], dict):
    raise QTableMetadataError(f"{where}: 'hyperparameters' must be an object; "
                              f"{fix}")
  return metadata


def _check_saved_space(metadata: dict[str, Any], expected_space: str | None,
                       where: str, kind: str = KIND_Q) -> str:
  space = metadata["state_space"]
  name = space["name"]
  n_states = _check_space(name, where)
  columns = _columns(kind, name)
  if expected_space is not None and name != expected_space:
    raise QTableSpaceError(
        f"{where}: table is for state space {name!r}, expected "
        f"{expected_space!r}; load the Q^{expected_space} table instead")
  if space["layout"] != STATE_LAYOUT_VERSION:
    raise QTableSpaceError(
        f"{where}: table uses state layout {space['layout']!r}, this mjsoccer "
        f"uses {STATE_LAYOUT_VERSION!r}; its state indices mean other states, "
        "retrain it")
  if space["n_states"] != n_states or space["n_actions"] != columns:
    raise QTableSpaceError(
        f"{where}: table declares {space['n_states']} states x "
        f"{space['n_actions']} columns but space {name!r} has {n_states} x "
        f"{columns} in mjsoccer.perception.states; retrain it")
  return name


def load_qtable(path: str | os.PathLike, *, expected_space: str | None = None,
                expected_kind: str = KIND_Q) -> LoadedQTable:
  """Reads and validates a table written by `save_qtable`, of kind ``expected_kind``.

  Raises a `QTableError` subclass naming the file, the problem and the fix if
  anything is wrong; never returns a partly valid table.
  """
  path = pathlib.Path(path)
  where = f"cannot load Q-table {str(path)!r}"
  if expected_space is not None:
    _check_space(expected_space, f"{where}: bad expected_space")
  if not path.is_file():
    raise QTableNotFoundError(f"{where}: no such file; check the path or "
                              "train and save the table first")
  values, metadata_text, visits = _read_arrays(path, where)
  metadata = _parse_metadata(metadata_text, where)
  kind = metadata.get("kind", KIND_Q)
  _check_kind(kind, where)
  if kind != expected_kind:
    raise QTableSpaceError(
        f"{where}: it holds a {kind.upper()}-table, expected a {expected_kind.upper()}-table; "
        "load the table this method reads (see CoordinationSpec.tables)")
  space = _check_saved_space(metadata, expected_space, where, kind)
  _check_values(values, space, where, kind)
  if visits is not None:
    visits = _checked_visits(visits, values.shape, where)
  return LoadedQTable(values=values, metadata=metadata, visits=visits)
