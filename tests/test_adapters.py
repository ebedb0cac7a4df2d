"""The batched simulator as Gymnasium's and Stable-Baselines3's vector envs."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from gymnasium.wrappers.vector import RecordEpisodeStatistics
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.vec_env import VecMonitor

import mjsoccer  # noqa: F401  (registers the ids)
from mjsoccer import paper
from mjsoccer.adapters.gym_vector import SoccerEnv
from mjsoccer.adapters.gym_vector import SoccerVectorEnv
from mjsoccer.adapters.sb3_vec import SoccerSB3VecEnv
from mjsoccer.perception import features
from mjsoccer.perception import memory
from mjsoccer.perception import states

FORWARD = 8


@pytest.mark.parametrize("observation, shape", [("state", ()), ("onehot", (states.N_STATES_C,)),
                                                ("features", (len(features.VECTOR_FIELDS),))])
def test_observations_lie_in_their_spaces(observation, shape):
  env = SoccerVectorEnv("shoot_avoid", 4, observation=observation)
  first, infos = env.reset(seed=0)
  assert env.observation_space.contains(first) and first.shape == (4, *shape) and infos == {}
  after = env.step(env.action_space.sample())[0]
  assert env.observation_space.contains(after)
  assert env.single_action_space == gym.spaces.Discrete(paper.NUM_ACTIONS)


def test_a_memory_designs_states_and_shoots_view_in_shoot_avoid():
  assert SoccerVectorEnv("shoot", 2, design="clock_near").single_observation_space.n == (
      memory.space_size("g@clock_near"))
  viewed = SoccerVectorEnv("shoot_avoid", 8, observation="features", view="shoot")
  vectors = viewed.reset(seed=1)[0]
  enemy = [i for i, name in enumerate(features.VECTOR_FIELDS) if name.startswith("enemy")]
  assert (vectors[:, enemy] == 0).all()  # Shoot's agent never saw an enemy.
  assert SoccerVectorEnv("shoot_avoid", 2, view="shoot").single_observation_space.n == 319


def test_an_ended_trial_restarts_in_the_same_step_and_hands_over_its_last_observation():
  env = SoccerVectorEnv("shoot", 3, observation="features", time_limit_steps=5)
  env.reset(seed=2)
  for _ in range(4):
    _, _, terminated, truncated, infos = env.step([0, 0, 0])  # Backward: no goal.
    assert not (terminated | truncated).any() and "final_obs" not in infos
  before = env._observations()
  observations, rewards, terminated, truncated, infos = env.step([0, 0, 0])
  assert truncated.all() and not terminated.any() and infos["_final_obs"].all()
  assert infos["final_info"]["trial_steps"].tolist() == [5, 5, 5]
  assert all(obs.shape == before[0].shape for obs in infos["final_obs"])
  # The observations returned are the second trials' first: placed by [2, i, 1].
  second = SoccerVectorEnv("shoot", 3, observation="features")
  second.reset(seed=2)
  second._episodes[:] = 1
  second._start(np.arange(3))
  assert np.array_equal(observations, second._observations())
  assert env.metadata["autoreset_mode"] == gym.vector.AutoresetMode.SAME_STEP


@pytest.mark.slow
def test_a_seed_repeats_the_trials_exactly():
  def trajectory(seed):
    env = SoccerVectorEnv("shoot_avoid", 4, observation="features")
    rows = [env.reset(seed=seed)[0]]
    actions = np.random.default_rng(0).integers(9, size=(30, 4))
    rows += [env.step(a)[0] for a in actions]
    return np.stack(rows)
  assert np.array_equal(trajectory(5), trajectory(5))
  assert not np.array_equal(trajectory(5), trajectory(6))


@pytest.mark.slow
def test_goals_pay_three_and_end_the_trial_and_contacts_cost_one():
  env = SoccerVectorEnv("shoot_avoid", 16, observation="state", mission_distance=0.3,
                        time_limit_steps=300)
  env.reset(seed=3)
  goals = contacts = 0
  for _ in range(300):
    _, rewards, terminated, _, infos = env.step(np.full(16, FORWARD))
    assert np.allclose(rewards, paper.REWARD_GOAL * infos["goal"]
                       + paper.REWARD_COLLISION * infos["collision"])
    assert (terminated == infos["goal"]).all()
    goals += int(infos["goal"].sum())
    contacts += int(infos["collision"].sum())
  assert goals > 0  # Driving straight from behind a near ball scores in some trials.


@pytest.mark.slow
def test_a_held_action_lasts_until_the_state_changes_or_the_cap():
  env = SoccerVectorEnv("shoot", 8, hold=True, max_hold_steps=30)
  states_now = env.reset(seed=4)[0]
  for _ in range(20):
    after, _, terminated, truncated, infos = env.step(np.full(8, 2))
    steps = infos["control_steps"]
    assert ((steps >= 1) & (steps <= 30)).all()
    ended = terminated | truncated
    changed = after != states_now
    assert (ended | changed | (steps == 30)).all()
    states_now = after


def test_make_vec_builds_the_batched_env_and_episode_statistics_follow():
  envs = gym.make_vec("mjsoccer/Shoot-v0", num_envs=4, vectorization_mode="vector_entry_point",
                      observation="features", time_limit_steps=20)
  assert isinstance(envs, SoccerVectorEnv) and envs.num_envs == 4
  recorded = RecordEpisodeStatistics(envs)
  recorded.reset(seed=0)
  for _ in range(20):
    *_, infos = recorded.step(recorded.action_space.sample())
  assert infos["episode"]["l"].tolist() == [20] * 4


@pytest.mark.slow
def test_the_single_env_view_passes_the_libraries_checkers():
  gym_check_env(SoccerEnv("shoot", observation="features", time_limit_steps=40),
                skip_render_check=True)
  sb3_check_env(SoccerEnv("shoot_avoid", observation="state", time_limit_steps=40))


def test_the_sb3_vec_env_reports_ends_as_sb3_expects():
  venv = VecMonitor(SoccerSB3VecEnv("shoot", 3, observation="features", time_limit_steps=6))
  venv.seed(7)
  first = venv.reset()
  assert first.shape == (3, len(features.VECTOR_FIELDS))
  for _ in range(6):
    venv.step_async(np.zeros(3, np.int64))
    observations, rewards, dones, infos = venv.step_wait()
  assert dones.all() and rewards.dtype == np.float32
  for info in infos:
    assert info["TimeLimit.truncated"] and info["terminal_observation"].shape == (23,)
    assert info["episode"]["l"] == info["trial_steps"] == 6 and info["control_steps"] == 1
  venv.seed(7)
  assert np.array_equal(venv.reset(), first)  # seed() takes effect at the next reset.


@pytest.mark.parametrize("options, message", [
    (dict(observation="camera"), "unknown observation 'camera'"),
    (dict(observation="features", design="clock"), "takes design 'paper'"),
    (dict(design="bit"), "18 actions"),
    (dict(view="avoid"), "another view needs task shoot_avoid"),
])
def test_bad_options_are_refused_with_the_fix(options, message):
  with pytest.raises(ValueError, match=message):
    SoccerVectorEnv("shoot", 2, **options)


def test_bad_actions_and_a_step_before_reset_are_refused():
  env = SoccerVectorEnv("shoot", 2)
  with pytest.raises(RuntimeError, match="reset"):
    env.step([0, 0])
  env.reset(seed=0)
  with pytest.raises(ValueError, match="2 integers in 0..8"):
    env.step([0, 9])


@pytest.mark.slow
def test_pixels_come_from_the_rendered_camera():
  env = SoccerVectorEnv("shoot", 2, observation="pixels", time_limit_steps=3)
  frames = env.reset(seed=0)[0]
  assert frames.shape == (2, 60, 80, 3) and frames.dtype == np.uint8 and frames.any()
  assert env.observation_space.contains(env.step([0, 0])[0])
  env.close()


class CountingStarts:
  """A `starts` object: every trial at 0.3 m, and what it heard."""

  def __init__(self):
    self.started, self.ended, self.abandoned = [], [], 0

  def start(self, index):
    self.started.append(index)
    return 0.3

  def record(self, index, goal):
    self.ended.append((index, goal))

  def abandon(self):
    self.abandoned += 1


def test_a_starts_object_places_the_trials_and_hears_how_they_end():
  starts = CountingStarts()
  env = SoccerVectorEnv("shoot", 2, starts=starts, time_limit_steps=3)
  env.reset(seed=0)
  assert starts.started == [0, 1] and starts.abandoned == 1
  for _ in range(3):
    env.step([0, 0])
  assert starts.ended == [(0, False), (1, False)] and starts.started == [0, 1, 0, 1]
