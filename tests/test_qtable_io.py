"""Tests of Q-table files: round trip, atomic writes and each bad file."""

import importlib.metadata
import json

import numpy as np
import pytest

from mjsoccer.learners import exploration
from mjsoccer.learners import qtable_io


def _values(n_states=319, seed=0):
  values = np.random.default_rng(seed).normal(size=(n_states, 9))
  values[0, :3] = [-0.0, 5e-324, -1e300]  # signed zero, subnormal, huge
  return values


def _save(path, values=None, space="g"):
  values = _values() if values is None else values
  return qtable_io.save_qtable(path, values, space=space,
                               hyperparameters={"alpha": 0.25, "gamma": 0.8},
                               seed=3)


def _write_raw(path, values, metadata):
  """An .npz written without save_qtable's checks."""
  arrays = {"values": values}
  if metadata is not None:
    arrays["metadata"] = np.array(
        metadata if isinstance(metadata, str) else json.dumps(metadata))
  with open(path, "wb") as f:
    np.savez(f, **arrays)


def _metadata(space="g", n_states=319, layout=qtable_io.STATE_LAYOUT_VERSION):
  return {"format": "mjsoccer-qtable", "format_version": 1,
          "state_space": {"name": space, "n_states": n_states, "n_actions": 9,
                          "layout": layout},
          "hyperparameters": {}, "seed": 0, "package_version": "0.1.0",
          "extra": {}}


def test_round_trip_is_bit_for_bit_with_metadata(tmp_path):
  values = _values()
  path = qtable_io.save_qtable(
      tmp_path / "q_g.npz", values, space="g",
      hyperparameters={"alpha": np.float64(0.25), "gamma": 0.8,
                       "temperature": exploration.goal_directed_schedule()},
      seed=np.int64(3), extra={"episodes": 10})
  loaded = qtable_io.load_qtable(path, expected_space="g")
  assert loaded.values.dtype == np.float64
  assert loaded.values.tobytes() == values.tobytes()
  meta = loaded.metadata
  assert meta["state_space"] == {"name": "g", "n_states": 319, "n_actions": 9,
                                 "layout": "mjsoccer-states-v1"}
  assert meta["format_version"] == qtable_io.FORMAT_VERSION
  assert meta["package_version"] == importlib.metadata.version("mjsoccer")
  assert loaded.hyperparameters["alpha"] == 0.25
  assert loaded.hyperparameters["temperature"]["start"] == 1.0
  assert loaded.seed == 3 and loaded.space == "g"
  assert meta["extra"] == {"episodes": 10}


@pytest.mark.parametrize("space, n_states", [("r", 11), ("c", 3770)])
def test_round_trip_other_spaces(tmp_path, space, n_states):
  values = _values(n_states)
  _save(tmp_path / "q.npz", values, space)
  loaded = qtable_io.load_qtable(tmp_path / "q.npz")
  np.testing.assert_array_equal(loaded.values, values)
  assert loaded.space == space


def test_save_leaves_no_temporary_file_and_replaces(tmp_path):
  _save(tmp_path / "q_g.npz", _values(seed=1))
  _save(tmp_path / "q_g.npz", _values(seed=2))
  assert [p.name for p in tmp_path.iterdir()] == ["q_g.npz"]
  np.testing.assert_array_equal(
      qtable_io.load_qtable(tmp_path / "q_g.npz").values, _values(seed=2))


def test_failed_save_keeps_the_old_file(tmp_path, monkeypatch):
  path = _save(tmp_path / "q_g.npz", _values(seed=1))
  before = path.read_bytes()

  def broken_savez(*args, **kwargs):
    raise OSError("disk full")

  monkeypatch.setattr(qtable_io.np, "savez", broken_savez)
  with pytest.raises(OSError, match="disk full"):
    _save(path, _values(seed=2))
  assert path.read_bytes() == before
  assert [p.name for p in tmp_path.iterdir()] == ["q_g.npz"]


@pytest.mark.parametrize("values, space, error", [
    (np.zeros((319, 9), np.float32), "g", qtable_io.QTableDTypeError),
    (np.zeros((11, 9)), "g", qtable_io.QTableShapeError),
    (np.full((319, 9), np.nan), "g", qtable_io.QTableNonFiniteError),
    (np.zeros((319, 9)), "x", qtable_io.QTableSpaceError),
])
def test_save_refuses_bad_tables(tmp_path, values, space, error):
  with pytest.raises(error, match="cannot save Q-table"):
    _save(tmp_path / "q.npz", values, space)
  assert not list(tmp_path.iterdir())


def test_save_refuses_unserialisable_hyperparameters(tmp_path):
  with pytest.raises(qtable_io.QTableMetadataError, match="JSON"):
    qtable_io.save_qtable(tmp_path / "q.npz", _values(), space="g",
                          hyperparameters={"f": object()}, seed=0)
  assert not list(tmp_path.iterdir())


def test_missing_file(tmp_path):
  path = tmp_path / "nope.npz"
  with pytest.raises(qtable_io.QTableNotFoundError, match="no such file"):
    qtable_io.load_qtable(path)
  with pytest.raises(FileNotFoundError, match="nope.npz"):
    qtable_io.load_qtable(path)


def test_truncated_file(tmp_path):
  path = _save(tmp_path / "q_g.npz")
  data = path.read_bytes()
  path.write_bytes(data[:len(data) // 2])
  with pytest.raises(qtable_io.QTableCorruptError, match="q_g.npz.*truncated"):
    qtable_io.load_qtable(path)


def test_random_bytes(tmp_path):
  path = tmp_path / "noise.npz"
  path.write_bytes(np.random.default_rng(0).bytes(4096))
  with pytest.raises(qtable_io.QTableCorruptError, match="noise.npz"):
    qtable_io.load_qtable(path)


def test_bare_npy_file(tmp_path):
  path = tmp_path / "bare.npz"
  with open(path, "wb") as f:
    np.save(f, np.zeros((319, 9)))
  with pytest.raises(qtable_io.QTableCorruptError, match="not an .npz"):
    qtable_io.load_qtable(path)


def test_missing_metadata(tmp_path):
  path = tmp_path / "q.npz"
  _write_raw(path, np.zeros((319, 9)), None)
  with pytest.raises(qtable_io.QTableMissingArrayError, match="'metadata'"):
    qtable_io.load_qtable(path)


def test_missing_values(tmp_path):
  path = tmp_path / "q.npz"
  with open(path, "wb") as f:
    np.savez(f, metadata=np.array(json.dumps(_metadata())))
  with pytest.raises(qtable_io.QTableMissingArrayError, match="'values'"):
    qtable_io.load_qtable(path)


def test_bad_metadata_json(tmp_path):
  path = tmp_path / "q.npz"
  _write_raw(path, np.zeros((319, 9)), "{not json")
  with pytest.raises(qtable_io.QTableMetadataError, match="not valid JSON"):
    qtable_io.load_qtable(path)


def test_metadata_missing_fields(tmp_path):
  path = tmp_path / "q.npz"
  metadata = _metadata()
  del metadata["seed"]
  _write_raw(path, np.zeros((319, 9)), metadata)
  with pytest.raises(qtable_io.QTableMetadataError, match="lacks.*seed"):
    qtable_io.load_qtable(path)


def test_wrong_shape(tmp_path):
  path = tmp_path / "q.npz"
  _write_raw(path, np.zeros((300, 9)), _metadata())
  with pytest.raises(qtable_io.QTableShapeError, match=r"\(300, 9\)"):
    qtable_io.load_qtable(path)


def test_wrong_dtype(tmp_path):
  path = tmp_path / "q.npz"
  _write_raw(path, np.zeros((319, 9), np.float32), _metadata())
  with pytest.raises(qtable_io.QTableDTypeError, match="float32"):
    qtable_io.load_qtable(path)


def test_nan_values(tmp_path):
  path = tmp_path / "q.npz"
  values = np.zeros((319, 9))
  values[4, 2] = np.nan
  _write_raw(path, values, _metadata())
  with pytest.raises(qtable_io.QTableNonFiniteError, match="1 NaN"):
    qtable_io.load_qtable(path)


def test_wrong_expected_space(tmp_path):
  path = _save(tmp_path / "q_g.npz")
  with pytest.raises(qtable_io.QTableSpaceError,
                     match="q_g.npz.*space 'g', expected 'r'"):
    qtable_io.load_qtable(path, expected_space="r")


def test_other_state_layout(tmp_path):
  path = tmp_path / "q.npz"
  _write_raw(path, np.zeros((319, 9)), _metadata(layout="mjsoccer-states-v0"))
  with pytest.raises(qtable_io.QTableSpaceError, match="retrain"):
    qtable_io.load_qtable(path)


def test_state_count_differs_from_the_states_module(tmp_path):
  path = tmp_path / "q.npz"
  _write_raw(path, np.zeros((300, 9)), _metadata(n_states=300))
  with pytest.raises(qtable_io.QTableSpaceError, match="319"):
    qtable_io.load_qtable(path)


def test_errors_are_value_errors():
  for error in (qtable_io.QTableNotFoundError, qtable_io.QTableCorruptError,
                qtable_io.QTableMissingArrayError,
                qtable_io.QTableMetadataError, qtable_io.QTableShapeError,
                qtable_io.QTableDTypeError, qtable_io.QTableNonFiniteError,
                qtable_io.QTableSpaceError):
    assert issubclass(error, qtable_io.QTableError)
    assert issubclass(error, ValueError)


def test_a_w_table_round_trips_and_is_never_read_as_a_q_table(tmp_path):
  w = np.linspace(-0.5, 1.5, 319)[:, None]
  path = qtable_io.save_qtable(tmp_path / "w.npz", w, space="g", kind="w",
                               hyperparameters={}, seed=0)
  loaded = qtable_io.load_qtable(path, expected_space="g", expected_kind="w")
  np.testing.assert_array_equal(loaded.values, w)
  assert loaded.kind == "w"
  with pytest.raises(qtable_io.QTableSpaceError, match="holds a W-table, expected a Q-table"):
    qtable_io.load_qtable(path)
  q = qtable_io.save_qtable(tmp_path / "q.npz", np.zeros((319, 9)), space="g",
                            hyperparameters={}, seed=0)
  assert qtable_io.load_qtable(q).kind == "q"
  with pytest.raises(qtable_io.QTableSpaceError, match="holds a Q-table, expected a W-table"):
    qtable_io.load_qtable(q, expected_kind="w")
  with pytest.raises(qtable_io.QTableShapeError, match="one W"):
    qtable_io.save_qtable(tmp_path / "bad.npz", np.zeros((319, 9)), space="g", kind="w",
                          hyperparameters={}, seed=0)


def test_visits_round_trip_and_are_absent_from_older_files(tmp_path):
  values = _values()
  visits = np.random.default_rng(1).integers(0, 5, size=values.shape)
  path = qtable_io.save_qtable(tmp_path / "q.npz", values, space="g", hyperparameters={},
                               seed=0, visits=visits.astype(np.int32))
  loaded = qtable_io.load_qtable(path)
  assert loaded.visits.dtype == np.int64
  np.testing.assert_array_equal(loaded.visits, visits)
  _save(tmp_path / "old.npz")
  assert qtable_io.load_qtable(tmp_path / "old.npz").visits is None


@pytest.mark.parametrize("visits, what", [
    (np.zeros((319, 8), np.int64), r"\(319, 8\)"),
    (np.full((319, 9), -1), "non-negative"),
    (np.zeros((319, 9)), "float64"),
])
def test_bad_visits_are_refused_on_save_and_load(tmp_path, visits, what):
  with pytest.raises(qtable_io.QTableShapeError, match=what):
    qtable_io.save_qtable(tmp_path / "q.npz", _values(), space="g", hyperparameters={},
                          seed=0, visits=visits)
  assert not (tmp_path / "q.npz").exists()
  path = tmp_path / "raw.npz"
  with open(path, "wb") as f:
    np.savez(f, values=_values(), metadata=np.array(json.dumps(_metadata())), visits=visits)
  with pytest.raises(qtable_io.QTableShapeError, match=what):
    qtable_io.load_qtable(path)
