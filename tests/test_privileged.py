"""The privileged teacher's observations and states, read from the true poses."""

import math

import numpy as np
import pytest

from mjsoccer.studies import privileged_teacher
from mjsoccer.tasks import privileged
from mjsoccer.tasks import vector
from mjsoccer.tasks.batched_env import BatchedVectorEnv


def _poses(robot, ball, enemy=None):
  poses = {"robot": np.array([robot], float), "ball": np.array([ball], float)}
  if enemy is not None:
    poses["enemy"] = np.array([enemy], float)
  return poses


def test_observations_are_in_the_robots_frame():
  # Robot at the origin facing +y (towards the goal): the goal's centre is 1 m ahead;
  # a ball at (-0.3, 0.2) is 0.2 ahead and 0.3 to the left; the enemy faces -y, behind.
  poses = _poses((0.0, 0.0, math.pi / 2), (-0.3, 0.2, 0.0), (0.5, 0.0, -math.pi / 2))
  obs = dict(zip(privileged.FIELDS, privileged.privileged_observations(poses)[0]))
  assert (obs["ball_x"], obs["ball_y"]) == pytest.approx((0.2, 0.3), abs=1e-6)
  assert (obs["goal_x"], obs["goal_y"]) == pytest.approx((1.0, 0.0), abs=1e-6)
  assert (obs["enemy_x"], obs["enemy_y"]) == pytest.approx((0.0, -0.5), abs=1e-6)
  assert (obs["enemy_heading_cos"], obs["enemy_heading_sin"]) == pytest.approx((-1.0, 0.0), abs=1e-6)
  assert obs["enemy_present"] == 1.0
  assert (obs["robot_x"], obs["robot_y"]) == (0.0, 0.0)
  assert (obs["robot_heading_cos"], obs["robot_heading_sin"]) == pytest.approx((0.0, 1.0), abs=1e-6)
  no_enemy = privileged.privileged_observations(_poses((0, 0, 0), (0.1, 0, 0)))[0]
  assert no_enemy[privileged.FIELDS.index("enemy_present")] == 0.0


def test_teacher_states_bin_bearing_distance_and_alignment():
  # Behind the ball on its line to the goal, facing it, 0.3 m away: aligned, dead ahead.
  bearing, distance, alignment = privileged.teacher_parts(
      _poses((0.0, 0.2, math.pi / 2), (0.0, 0.5, 0.0)))
  assert (bearing[0], distance[0], alignment[0]) == pytest.approx((0.0, 0.3, 0.0), abs=1e-6)
  state = privileged.teacher_states(_poses((0.0, 0.2, math.pi / 2), (0.0, 0.5, 0.0)))[0]
  rest, flags = divmod(int(state), privileged.N_FLAGS)
  b, rest = divmod(rest, privileged.N_DISTANCES * privileged.N_ALIGNMENTS)
  d, a = divmod(rest, privileged.N_ALIGNMENTS)
  assert (b, d, a) == (privileged.N_BEARINGS // 2, 1, privileged.N_ALIGNMENTS // 2)
  assert flags == 0  # The ball 0.5 m from the goal, clear of the walls.
  by_wall = privileged.teacher_states(_poses((0.0, -0.5, 0.0), (0.9, -0.5, 0.0)))[0]
  assert by_wall % privileged.N_FLAGS == 3  # Near the right wall, 1.7 m from the goal.
  # The same ball seen from its goal side: the robot must go round it (|alignment| 180).
  _, _, behind = privileged.teacher_parts(_poses((0.0, 0.8, -math.pi / 2), (0.0, 0.5, 0.0)))
  assert abs(behind[0]) == pytest.approx(180.0, abs=1e-6)
  # A ball to the robot's left has a positive bearing.
  left, _, _ = privileged.teacher_parts(_poses((0.0, 0.0, 0.0), (0.0, 0.4, 0.0)))
  assert left[0] == pytest.approx(90.0)
  rng = np.random.default_rng(0)
  many = {"robot": np.c_[rng.uniform(-1, 1, (20000, 2)), rng.uniform(-4, 4, 20000)],
          "ball": np.c_[rng.uniform(-1, 1, (20000, 2)), np.zeros(20000)]}
  states = privileged.teacher_states(many)
  assert states.min() >= 0 and states.max() < privileged.N_STATES_P
  assert np.unique(states).size > privileged.N_STATES_P // 3


def test_the_privileged_env_adds_the_teachers_state_to_the_cameras():
  env = privileged.PrivilegedVectorEnv(BatchedVectorEnv("shoot_avoid", 3, seed=1))
  env.start_trials(np.arange(3), [vector.TrialStart(seed=[5, k]) for k in range(3)])
  observed = env.observe()
  assert set(observed) == {"g", "r", "c", "p"}
  np.testing.assert_array_equal(observed["p"], privileged.teacher_states(env.physics.poses()))
  step = env.step(np.full(3, 8), np.ones(3, bool))
  np.testing.assert_array_equal(step.states["p"], privileged.teacher_states(env.physics.poses()))
  assert env.privileged_observations().shape == (3, len(privileged.FIELDS))
  env.close()
  with pytest.raises(ValueError, match="reads the ball, which task 'avoid' has not"):
    privileged.PrivilegedVectorEnv(BatchedVectorEnv("avoid", 1))


@pytest.mark.slow
def test_the_teacher_study_learns_a_table_over_the_privileged_states(tmp_path):
  args = privileged_teacher.TeacherArgs(steps=1500, seeds=(0,), trials=4, curve_every=1000,
                                        curve_trials=4, check_trials=6,
                                        work=str(tmp_path / "work"), out=str(tmp_path / "out"))
  result = privileged_teacher.run(args)
  check = result["state_check"]
  assert check["controller"]["trials"] == 6 and check["cloned_table"]["trials"] == 4
  assert check["states_seen"] > 10
  seed = result["seeds"][0]
  assert [p["step"] for p in seed["curve"]][-1] >= 1500
  assert seed["random_starts"]["trials"] == 4 and seed["easy_missions"]["trials"] == 4
  saved = np.load(tmp_path / "work" / "teacher_seed0.npz")
  assert saved["q"].shape == saved["visits"].shape == (privileged.N_STATES_P, 9)
  assert saved["visits"].sum() > 100  # It learned over the teacher's states.
  assert privileged_teacher.run(args)["seeds"][0]["curve"] == seed["curve"]  # Kept, not relearned.
  with pytest.raises(ValueError, match="steps=0 must be >= 1"):
    privileged_teacher.TeacherArgs(steps=0)


def test_the_adapters_offer_the_poses_as_a_teachers_observation():
  from mjsoccer.adapters.gym_vector import SoccerVectorEnv
  env = SoccerVectorEnv("shoot_avoid", 3, observation="privileged")
  first, _ = env.reset(seed=2)
  assert env.observation_space.contains(first) and first.shape == (3, len(privileged.FIELDS))
  np.testing.assert_allclose(first, privileged.privileged_observations(env._env.physics.poses()))
  assert (first[:, privileged.FIELDS.index("enemy_present")] == 1).all()
  after = env.step(np.full(3, 8))[0]
  assert env.observation_space.contains(after)
  shooter = SoccerVectorEnv("shoot_avoid", 2, observation="privileged", view="shoot")
  seen = shooter.reset(seed=2)[0]
  assert (seen[:, [i for i, f in enumerate(privileged.FIELDS) if f.startswith("enemy_")]] == 0).all()
  with pytest.raises(ValueError, match="acts every control step"):
    SoccerVectorEnv("shoot", 2, observation="privileged", hold=True)
