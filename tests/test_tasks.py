"""Contract tests over every task, in the manner of dm_control's suite_test."""

import math
import unittest

import numpy as np
import pytest
from dm_env import specs
from dm_env import test_utils

from mjsoccer import paper
from mjsoccer import tasks
from mjsoccer.perception import states

SHORT = dict(time_limit_steps=40)
SOURCES = ("rendered", "projected")


def _random_policy(env, rng):
  return np.int32(rng.integers(env.action_spec().num_values))


@pytest.fixture(params=SOURCES)
def source(request):
  return request.param


@pytest.mark.parametrize("task", tasks.TASKS)
class TestContract:

  def test_observations_match_their_specs_and_are_finite(self, task, source):
    env = tasks.load(task, seed=0, state_source=source, **SHORT)
    obs_spec = env.observation_spec()
    rng = np.random.default_rng(0)
    timestep = env.reset()
    for _ in range(30):
      for key, spec in obs_spec.items():
        value = timestep.observation[key]
        spec.validate(value)
        assert np.all(np.isfinite(value)), key
      timestep = env.step(_random_policy(env, rng))

  def test_same_seed_gives_the_same_trajectory(self, task, source):
    def rollout():
      env = tasks.load(task, seed=7, state_source=source, **SHORT)
      rng = np.random.default_rng(1)
      env.reset()
      trace = []
      for _ in range(25):
        ts = env.step(_random_policy(env, rng))
        trace.append(({k: v.copy() for k, v in ts.observation.items()},
                      [env.physics.pose(n) for n in env.physics.objects]))
      return trace
    first, second = rollout(), rollout()
    for (obs_a, pose_a), (obs_b, pose_b) in zip(first, second):
      assert obs_a.keys() == obs_b.keys()
      for key in obs_a:
        np.testing.assert_array_equal(obs_a[key], obs_b[key])
      assert pose_a == pose_b

  def test_initial_state_is_randomised(self, task):
    env = tasks.load(task, seed=3, **SHORT)
    starts = []
    for _ in range(3):
      env.reset()
      starts.append(env.physics.pose("robot"))
    assert len(set(starts)) == 3

  def test_consecutive_observations_do_not_share_memory(self, task, source):
    env = tasks.load(task, seed=0, state_source=source, **SHORT)
    first = env.reset().observation
    second = env.step(np.int32(paper.FORWARD_ACTION)).observation
    for key in first:
      assert not np.shares_memory(first[key], second[key]), key

  def test_trial_ends_at_the_time_limit_with_discount_one(self, task):
    env = tasks.load(task, seed=0, time_limit_steps=12)
    env.reset()
    env.physics.set_pose("robot", 0.0, -0.8, -math.pi / 2)  # Facing the south wall.
    steps = 0
    while True:
      ts = env.step(np.int32(paper.STOP_ACTION))
      steps += 1
      if ts.last():
        break
    assert steps == 12 and ts.discount == 1.0


class TestDmEnvShoot(test_utils.EnvironmentTestMixin, unittest.TestCase):
  def make_object_under_test(self):
    return tasks.load("shoot", seed=0, **SHORT)


class TestDmEnvAvoid(test_utils.EnvironmentTestMixin, unittest.TestCase):
  def make_object_under_test(self):
    return tasks.load("avoid", seed=0, **SHORT)


class TestDmEnvShootAvoid(test_utils.EnvironmentTestMixin, unittest.TestCase):
  def make_object_under_test(self):
    return tasks.load("shoot_avoid", seed=0, **SHORT)


class TestDmEnvShootAvoidProjected(test_utils.EnvironmentTestMixin,
                                   unittest.TestCase):
  def make_object_under_test(self):
    return tasks.load("shoot_avoid", seed=0, state_source="projected", **SHORT)


class TestDmEnvShootProjected(test_utils.EnvironmentTestMixin, unittest.TestCase):
  def make_object_under_test(self):
    return tasks.load("shoot", seed=0, state_source="projected", **SHORT)


def test_task_list_and_observation_keys():
  assert tasks.TASKS == ("shoot", "avoid", "shoot_avoid")
  keys = {t: set(tasks.load(t, seed=0).observation_spec()) for t in tasks.TASKS}
  assert keys["shoot"] == {"pixels", "state_g", "goal_scored"}
  assert keys["avoid"] == {"pixels", "state_r", "collision"}
  assert keys["shoot_avoid"] == {"pixels", "state_g", "state_r", "state_c", "goal_scored",
                                 "collision"}
  projected = {t: set(tasks.load(t, seed=0, state_source="projected").observation_spec())
               for t in tasks.TASKS}
  assert projected == {t: keys[t] - {"pixels"} for t in tasks.TASKS}
  spec = tasks.load("shoot_avoid", seed=0).observation_spec()
  assert spec["state_g"].num_values == 319 and spec["state_r"].num_values == 11
  assert spec["state_c"].num_values >= 319 * 11
  assert isinstance(tasks.load("shoot").action_spec(), specs.DiscreteArray)


def test_unknown_task_names_the_valid_ones():
  with pytest.raises(ValueError, match="unknown task 'shot'; choose one of: shoot, avoid, shoot_avoid"):
    tasks.load("shot")


@pytest.mark.parametrize("options,message", [
    (dict(colour="red"), "unknown option.*'colour'.*valid options"),
    (dict(image_width=4), "image_width=4 is invalid"),
    (dict(time_limit_steps=0), "time_limit_steps=0 is invalid"),
    (dict(enemy_mode="hunter"),
     "unknown enemy_mode 'hunter'; choose one of: paper, calibrated, static, goalkeeper"),
    (dict(mission_distance=-1.0), "mission_distance=-1.0 is invalid"),
    (dict(state_source="drawn"),
     "unknown state_source 'drawn'; choose one of: rendered, projected"),
    (dict(state_source="projected", image_width=160, image_height=120),
     "image_height=120 is too tall for state_source='projected'"),
    (dict(perception="defaults"), "perception must be a PerceptionConfig or None"),
])
def test_bad_options_are_refused_clearly(options, message):
  with pytest.raises(ValueError, match=message):
    tasks.load("shoot_avoid", **options)


def test_projected_env_renders_nothing_and_perceives_like_the_rendered_one():
  rendered = tasks.load("shoot_avoid", seed=4, enemy_mode="static")
  projected = tasks.load("shoot_avoid", seed=4, enemy_mode="static",
                         state_source="projected")
  for env in (rendered, projected):
    env.reset()
    env.physics.set_pose("robot", 0.0, -0.5, math.pi / 2)
    env.physics.set_pose("ball", 0.01, -0.1)  # 0.4 m ahead, 1.4 degrees right.
    env.physics.set_pose("enemy", -0.8, 0.6, 0.0)
  obs = [env.step(np.int32(paper.STOP_ACTION)).observation
         for env in (rendered, projected)]
  assert "pixels" not in obs[1]
  assert not getattr(projected.physics, "_renderers", {})
  for key in ("state_g", "state_r", "state_c"):
    assert obs[0][key] == obs[1][key], key
  assert projected.task.last_percept.masks is None
  assert projected.task.last_percept.label("g").startswith("ball:center/")


def test_bad_actions_are_refused_clearly():
  env = tasks.load("shoot", seed=0)
  env.reset()
  with pytest.raises(ValueError, match="action 9 is invalid"):
    env.step(np.int32(9))


def test_set_pose_round_trips_and_the_next_observation_shows_it():
  env = tasks.load("shoot_avoid", seed=0, enemy_mode="static")
  env.reset()
  physics = env.physics
  physics.set_pose("robot", 0.1, -0.2, 0.5)
  assert physics.pose("robot") == pytest.approx((0.1, -0.2, 0.5))
  # Put the ball straight ahead, close: the next observation sees it large, centred.
  physics.set_pose("robot", 0.0, -0.5, math.pi / 2)
  physics.set_pose("ball", 0.0, -0.25)  # 0.25 m ahead of the camera.
  physics.set_pose("enemy", 0.8, -0.8, 0.0)
  ts = env.step(np.int32(paper.STOP_ACTION))
  ball, _ = states.decode_g(ts.observation["state_g"])
  assert states.ball_label(ball) == "ball:center/large"
  with pytest.raises(ValueError, match="unknown object 'goalie'"):
    physics.pose("goalie")
  with pytest.raises(ValueError, match="off the field"):
    physics.set_pose("ball", 3.0, 0.0)


def test_goal_ends_the_trial_with_reward_three():
  env = tasks.load("shoot", seed=0)
  env.reset()
  env.physics.set_pose("robot", 0.0, 0.62, math.pi / 2)
  env.physics.set_pose("ball", 0.0, 0.8)
  for _ in range(120):
    ts = env.step(np.int32(paper.FORWARD_ACTION))
    if ts.last():
      break
  assert ts.last() and ts.discount == 0.0
  assert ts.reward == 3.0 and ts.observation["goal_scored"] == 1


def test_collision_is_reported_with_reward_minus_one():
  env = tasks.load("avoid", seed=0, enemy_mode="static")
  env.reset()
  env.physics.set_pose("robot", -0.5, 0.0, 0.0)
  env.physics.set_pose("enemy", 0.0, 0.0, 0.0)
  collided = []
  for _ in range(60):
    ts = env.step(np.int32(paper.FORWARD_ACTION))
    collided.append((int(ts.observation["collision"]), ts.reward))
  assert (1, -1.0) in collided
  assert collided[0] == (0, 0.0)  # 0.32 m apart at the start.


@pytest.mark.slow
def test_static_enemy_stays_and_goalkeeper_guards_the_goal():
  env = tasks.load("shoot_avoid", seed=0, enemy_mode="static")
  env.reset()
  start = env.physics.pose("enemy")
  for _ in range(30):
    env.step(np.int32(paper.STOP_ACTION))
  assert env.physics.pose("enemy")[:2] == pytest.approx(start[:2], abs=1e-3)

  env = tasks.load("shoot_avoid", seed=0, enemy_mode="goalkeeper")
  env.reset()
  env.physics.set_pose("robot", -0.8, -0.8, 0.0)
  env.physics.set_pose("ball", 0.0, 0.0)
  env.physics.set_pose("enemy", 0.6, 0.0, math.pi / 2)
  for _ in range(300):
    env.step(np.int32(paper.STOP_ACTION))
  x, y, _ = env.physics.pose("enemy")
  assert math.hypot(x - 0.0, y - 0.75) < 0.1  # 0.25 m in front of the goal, on the ball's line.


def test_paper_enemy_chases_a_robot_it_sees():
  """Over many trials, an enemy facing the robot ends closer than one facing away."""
  def mean_final_distance(facing):
    env = tasks.load("avoid", seed=11, enemy_mode="paper")
    distances = []
    for _ in range(6):
      env.reset()
      env.physics.set_pose("robot", 0.0, -0.6, 0.0)
      env.physics.set_pose("enemy", 0.0, 0.4, facing)
      for _ in range(45):
        env.step(np.int32(paper.STOP_ACTION))
      x, y, _ = env.physics.pose("enemy")
      distances.append(math.hypot(x, y + 0.6))
    return np.mean(distances)
  assert mean_final_distance(-math.pi / 2) < mean_final_distance(math.pi / 2) - 0.1


def test_the_camera_angle_is_a_task_option_that_perception_follows():
  import math

  from mjsoccer.perception import PerceptionConfig
  env = tasks.load("shoot", seed=0, camera_fov_deg=60.0)
  env.reset()
  camera = env.physics.model.ptr.camera("robot/eye").id
  fovy = env.physics.model.ptr.cam_fovy[camera]
  assert math.degrees(2 * math.atan(math.tan(math.radians(fovy) / 2) * 80 / 60)) == (
      pytest.approx(60.0))
  assert env.task.options.perception_config().horizontal_fov_deg == 60.0
  env.physics.close_renderers()
  with pytest.raises(ValueError, match="differs from camera_fov_deg=60"):
    tasks.load("shoot", camera_fov_deg=60.0, perception=PerceptionConfig())
  with pytest.raises(ValueError, match="camera_fov_deg=180 is invalid"):
    tasks.load("shoot", camera_fov_deg=180)


def test_a_wider_camera_sees_the_ball_from_more_starts():
  import numpy as np

  from mjsoccer.tasks.batched_env import BatchedVectorEnv
  from mjsoccer.tasks.vector import TrialStart
  seen = {}
  for fov in (30.0, 90.0):
    env = BatchedVectorEnv("shoot", 64, seed=0, camera_fov_deg=fov)
    env.start_trials(np.arange(64), [TrialStart(seed=[1, i]) for i in range(64)])
    ball_seen = env.observe()["g"] < 261  # S^g states 261+ have the ball lost.
    seen[fov] = set(np.flatnonzero(ball_seen).tolist())
    env.close()
  # Same placements: more of them show the ball (a far ball may drop below the
  # minimum blob at 90 degrees, where it spans a third of the pixels).
  assert len(seen[90.0]) >= 2 * len(seen[30.0]) > 0
