"""The compiled kernels give the bits of their numpy twins.

Projected perception (`mjsoccer.perception.projection_kernels`) and the Q
updates (`mjsoccer.learners.update_kernels`) run compiled in training; a
faster loop that saw or learned anything else would be another experiment.
Each kernel is compared with the numpy code it replaces, on random and on
simulated inputs, with the edge cases: an empty batch, nothing in view, every
pair repeated, a state never seen.
"""

import dataclasses

import numpy as np
import pytest

from mjsoccer import compiled
from mjsoccer.learners import q_learning
from mjsoccer.learners import update_kernels
from mjsoccer.perception import projection
from mjsoccer.perception.column_blobs import BlobMeasure
from mjsoccer.studies import agreement
from mjsoccer.tasks import projected
from mjsoccer.tasks import soccer
from mjsoccer.tasks.batched import BatchedSoccerPhysics

pytestmark = pytest.mark.skipif(not compiled.AVAILABLE, reason="numba is not installed")


def _projectors(**growths):
  base = projected.make_projector(soccer.make_physics(soccer.TASK_KINDS["shoot_avoid"]))
  return tuple(projection.Projector(base.camera, base.geometry, compiled=flag, **growths)
               for flag in (True, False))


def _assert_same_features(fast, slow):
  for name in ("ball", "goal", "enemy"):
    for field in dataclasses.fields(getattr(fast, name)):
      got, want = getattr(getattr(fast, name), field.name), getattr(getattr(slow, name),
                                                                     field.name)
      assert got.dtype == want.dtype, (name, field.name)
      np.testing.assert_array_equal(got, want, err_msg=f"{name}.{field.name}", strict=True)


def _simulated_poses(num_scenes: int, steps: int, seed: int):
  """Camera and object poses of scenes of every `agreement` kind, placed and
  then driven by random actions (so the cameras pitch and roll)."""
  rng = np.random.default_rng(seed)
  sims = BatchedSoccerPhysics("shoot_avoid", num_scenes, nthread=1, enemy_mode="static")
  scenes = [agreement.scene_poses(rng, kind)
            for kind in np.resize(agreement.SCENE_KINDS, num_scenes)]
  sims.place(np.arange(num_scenes), {name: np.array([s[name] for s in scenes])
                                     for name in sims.objects})
  poses = []
  for _ in range(steps):
    cam_pos, cam_mat = sims.camera_poses()
    frames = sims.body_frames()
    poses.append((cam_pos, cam_mat, frames["ball"][0], *frames["enemy"]))
    sims.step(rng.integers(0, 9, num_scenes), enemy_motors=rng.uniform(-1, 1, (num_scenes, 2)))
  return poses


def test_projection_kernels_give_the_numpy_features_on_simulated_scenes():
  fast, slow = _projectors()
  for poses in _simulated_poses(num_scenes=256, steps=40, seed=0):
    _assert_same_features(fast(*poses), slow(*poses))


def test_projection_kernels_with_grown_outlines_and_without_objects():
  # Box outlines grown sideways take the kernels' hypot path.
  fast, slow = _projectors(enemy_growth=projection.EdgeGrowth(top=0.2, bottom=-0.1, side=0.3),
                           ball_growth=projection.EdgeGrowth(top=0.1, bottom=0.2, side=0.25))
  for poses in _simulated_poses(num_scenes=96, steps=3, seed=1):
    _assert_same_features(fast(*poses), slow(*poses))
    _assert_same_features(fast(*poses[:2]), slow(*poses[:2]))  # Goal alone: shoot's scenes.
    empty = tuple(array[:0] for array in poses)
    _assert_same_features(fast(*empty), slow(*empty))


def _random_column_masks(rng, rows: int, width: int) -> np.ndarray:
  """Runs of rows in runs of columns, with gaps, touching diagonals and ties."""
  masks = np.zeros((rows, width), np.uint64)
  for r in range(rows):
    w = int(rng.integers(0, 4))
    while w < width:
      length = int(rng.integers(1, 12))
      top = int(rng.integers(0, 50))
      for column in range(w, min(width, w + length)):
        top = int(np.clip(top + rng.integers(-2, 3), 0, 55))
        bottom = top + int(rng.integers(1, 6))
        masks[r, column] = np.uint64((1 << bottom) - (1 << top))
      w += length + int(rng.integers(0, 4))
  masks[rng.random(rows) < 0.1] = 0  # Empty rows.
  masks[0] = np.uint64(1 << 63)  # The top bit alone.
  return masks


def test_blob_kernel_measures_what_numpy_measures():
  rng = np.random.default_rng(2)
  masks = _random_column_masks(rng, rows=3000, width=80)
  twin = np.concatenate([masks, masks[:, ::-1]])  # Equal runs: the first one wins.
  for min_pixels in (1, 3, 40):
    fast, slow = (BlobMeasure(80, min_pixels, compiled=flag) for flag in (True, False))
    for goal in (False, True):
      got, want = fast(twin, goal=goal), slow(twin, goal=goal)
      for field in dataclasses.fields(want):
        np.testing.assert_array_equal(getattr(got, field.name), getattr(want, field.name),
                                      err_msg=field.name, strict=True)
  empty = np.zeros((0, 80), np.uint64)
  assert BlobMeasure(80, 3, compiled=True)(empty, goal=True).area.shape == (0,)


def _transitions(rng, n: int, n_states: int, repeat: bool):
  state = rng.integers(0, 5 if repeat else n_states, n)
  action = rng.integers(0, 9, n) if not repeat else np.zeros(n, np.int64)
  return (state, action, rng.normal(size=n), rng.uniform(0, 0.99, n),
          rng.integers(0, n_states, n), rng.random(n) < 0.2)


@pytest.mark.parametrize("backup", ["max", "min"])
@pytest.mark.parametrize("n, repeat", [(0, False), (1, False), (7, False), (7, True),
                                       (300, False), (300, True)])
def test_q_update_kernel_gives_the_numpy_tables(backup, n, repeat):
  rng = np.random.default_rng(n + repeat)
  n_states = 40
  q = rng.normal(size=(n_states, 9))
  q[n_states - 1] = 0.0  # A state never seen.
  fast, slow = q.copy(), q.copy()
  for _ in range(5):
    transitions = _transitions(rng, n, n_states - 1, repeat)
    q_learning.batch_update(fast, *transitions, 0.25, backup)
    q_learning.batch_update_numpy(slow, *transitions, 0.25, backup)
  assert fast.tobytes() == slow.tobytes()
  assert n == 0 or not np.array_equal(fast, q)  # The update did something.


@pytest.mark.parametrize("backup", ["max", "min"])
def test_replay_kernel_gives_the_numpy_rounds(backup):
  rng = np.random.default_rng(5)
  q = rng.normal(size=(30, 9))
  stored = [np.ascontiguousarray(a) for a in _transitions(rng, 50, 30, repeat=False)]
  drawn = rng.integers(0, 50, (16, 12))
  drawn[3] = 7  # A round that replays one pair twelve times.
  fast, slow = q.copy(), q.copy()
  q_learning.replay_update(fast, drawn, *stored, 0.1, backup)
  for rows in drawn:
    q_learning.batch_update_numpy(slow, *(a[rows] for a in stored), 0.1, backup)
  assert fast.tobytes() == slow.tobytes()
  assert update_kernels.AVAILABLE


def test_pose_kernel_gives_the_numpy_rotations():
  from mjsoccer.tasks import pose_kernels
  from mjsoccer.tasks.batched import _quat_to_mat
  rng = np.random.default_rng(6)
  joints = rng.normal(size=(5000, 3, 7))  # Unnormalised, as integration leaves them.
  joints[0, 0, 3:] = (1.0, 0.0, 0.0, 0.0)
  quats = joints[:, :, 3:]
  assert pose_kernels.quat_to_mat(np.ascontiguousarray(quats)).tobytes() == (
      _quat_to_mat(quats).tobytes())
  assert pose_kernels.quat_to_mat(np.zeros((0, 3, 4))).shape == (0, 3, 3, 3)


def test_percept_kernel_gives_the_numpy_codes_states_and_memory():
  from mjsoccer import perception
  fast_projector, _ = _projectors()
  config = perception.PerceptionConfig()
  fast, slow = (perception.BatchPerception(config, n_scenes=200, compiled=flag)
                for flag in (True, False))
  rng = np.random.default_rng(7)
  sides = rng.integers(0, 2, 200)
  for percept in (fast, slow):
    percept.reset(np.arange(200), sides)
  for step, poses in enumerate(_simulated_poses(num_scenes=200, steps=30, seed=3)):
    features = fast_projector(*poses)
    ids = None if step % 3 else np.sort(rng.choice(200, 200, replace=False)[:120])
    if ids is not None:
      features = perception.features.FeatureBatch(
          **{name: _rows(getattr(features, name), ids) for name in ("ball", "goal", "enemy")},
          width=features.width, height=features.height)
    got, want = fast(features, ids), slow(features, ids)
    for field in dataclasses.fields(want):
      np.testing.assert_array_equal(getattr(got, field.name), getattr(want, field.name),
                                    err_msg=field.name, strict=True)
    for name in fast.memory.FIELDS:
      np.testing.assert_array_equal(getattr(fast.memory, name), getattr(slow.memory, name),
                                    err_msg=name, strict=True)
  assert fast.memory.ball_seen.any()


def _rows(object_batch, ids):
  return type(object_batch)(**{field.name: getattr(object_batch, field.name)[ids]
                               for field in dataclasses.fields(object_batch)})
