"""The Gymnasium envs (the registrations, and the batched simulator's single
view) follow Gymnasium's letter: its checker and SB3's, seeding, step order."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.utils.env_checker import data_equivalence
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from mjsoccer import gym_envs
from mjsoccer.adapters.gym_vector import SoccerEnv


@pytest.mark.parametrize("state_source", [pytest.param("rendered", marks=pytest.mark.slow),
                                          "projected"])
@pytest.mark.parametrize("gym_id", list(gym_envs.GYM_IDS))
def test_both_checkers_pass_with_warnings_as_errors(gym_id, state_source):
  env = gym.make(gym_id, time_limit_steps=30, state_source=state_source)
  with warnings.catch_warnings():
    warnings.simplefilter("error")
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped)
  env.close()


def _run(env, seed, steps):
  """The observations, rewards and ends of ``steps`` seeded random actions
  from ``reset(seed=seed)``, reset without a seed after each end."""
  rows = [env.reset(seed=seed)[0]]
  for action in np.random.default_rng(0).integers(env.action_space.n, size=steps).tolist():
    observation, reward, terminated, truncated, info = env.step(action)
    rows.append((observation, reward, terminated, truncated, info["poses"]))
    if terminated or truncated:
      rows.append(env.reset()[0])
  return rows


@pytest.mark.parametrize("task", ["shoot", "avoid", "shoot_avoid"])
def test_a_second_reset_with_the_seed_repeats_the_run_as_a_fresh_env_does(task):
  # 150 steps of trials of 60: the later trials come from the stream the seed set.
  options = dict(task=task, time_limit_steps=60, state_source="projected")
  env = gym_envs.SoccerGymEnv(**options)
  first = _run(env, 5, 150)
  other = _run(env, 6, 20)
  assert data_equivalence(first, _run(env, 5, 150), exact=True)
  assert data_equivalence(first, _run(gym_envs.SoccerGymEnv(**options), 5, 150), exact=True)
  assert not data_equivalence(first[:len(other)], other)


@pytest.mark.slow
def test_a_second_reset_with_the_seed_repeats_the_rendered_run():
  env = gym.make("mjsoccer/ShootAvoid-v0", time_limit_steps=20)
  first = _run(env, 5, 40)
  _run(env, 6, 5)
  assert data_equivalence(first, _run(env, 5, 40), exact=True)
  env.close()


@pytest.mark.parametrize("make", [
    lambda: gym.make("mjsoccer/Shoot-v0", time_limit_steps=3, state_source="projected"),
    lambda: gym_envs.SoccerGymEnv("shoot", time_limit_steps=3, state_source="projected"),
    lambda: SoccerEnv("shoot", observation="features", time_limit_steps=3),
], ids=["made", "dm_control", "batched"])  # gym.make's wrappers, then the two envs alone.
def test_a_step_after_the_end_asks_for_a_reset_as_gymnasium_does(make):
  env = make()
  with pytest.raises(gym.error.ResetNeeded, match=r"env.step\(\) before"):
    env.step(0)
  env.reset(seed=0)
  for _ in range(3):
    *_, truncated, _ = env.step(0)
  assert truncated
  with pytest.raises(gym.error.ResetNeeded, match=r"after an episode has ended .*env.reset\(\)"):
    env.step(0)
  env.reset()
  assert env.step(0)[3] is False  # The next trial runs.
  env.close()


def test_reset_options_set_the_mission_distance_or_are_refused():
  env = gym_envs.SoccerGymEnv("shoot", state_source="projected")
  random_start = env.reset(seed=3)[1]["poses"]
  easy = gym_envs.SoccerGymEnv("shoot", state_source="projected", mission_distance=0.2)
  easy_start = easy.reset(seed=3)[1]["poses"]
  assert data_equivalence(env.reset(seed=3, options={"mission_distance": 0.2})[1]["poses"],
                          easy_start, exact=True)
  assert not data_equivalence(random_start, easy_start)
  # The distance holds for the trials from then on, seeded or not.
  assert data_equivalence(env.reset(seed=3)[1]["poses"], easy_start, exact=True)
  assert data_equivalence(env.reset()[1]["poses"], easy.reset()[1]["poses"], exact=True)
  with pytest.raises(ValueError, match=r"unknown reset options \['distance'\]"):
    env.reset(options={"distance": 0.2})
  with pytest.raises(ValueError, match="mission_distance=-1"):
    env.reset(options={"mission_distance": -1})
  assert data_equivalence(env.reset(seed=3)[1]["poses"], easy_start, exact=True)  # Unchanged.
  env.close()


def test_time_limit_truncates_and_a_goal_terminates():
  env = gym.make("mjsoccer/Shoot-v0", time_limit_steps=5).unwrapped
  obs, info = env.reset(seed=0)
  assert env.observation_space.contains(obs)
  assert set(info["poses"]) == {"robot", "ball"}
  for _ in range(5):
    obs, reward, terminated, truncated, info = env.step(4)
  assert truncated and not terminated

  env = gym.make("mjsoccer/Shoot-v0", time_limit_steps=200).unwrapped
  env.reset(seed=1)
  env.dm_env.physics.set_pose("robot", 0.0, 0.62, np.pi / 2)
  env.dm_env.physics.set_pose("ball", 0.0, 0.8)
  for _ in range(200):
    obs, reward, terminated, truncated, info = env.step(8)
    if terminated or truncated:
      break
  assert terminated and not truncated and reward == 3.0
  env.close()


def test_render_gives_the_overhead_view():
  env = gym.make("mjsoccer/ShootAvoid-v0", render_mode="rgb_array")
  env.reset(seed=0)
  frame = env.render()
  assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
  env.close()


@pytest.mark.parametrize("code", [
    "import gymnasium as gym, mjsoccer; gym.make('mjsoccer/ShootAvoid-v0', time_limit_steps=5)",
    "import gymnasium as gym; gym.make('mjsoccer.gym_envs:mjsoccer/ShootAvoid-v0')",
])
@pytest.mark.slow
def test_gym_ids_work_with_and_without_the_module_prefix(code):
  import subprocess
  import sys
  result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
  assert result.returncode == 0, result.stderr[-2000:]


def test_importing_mjsoccer_registers_without_loading_mujoco():
  import subprocess
  import sys
  code = ("import sys, gymnasium, mjsoccer; assert 'mjsoccer/Shoot-v0' in gymnasium.registry; "
          "assert 'mujoco' not in sys.modules")
  result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
  assert result.returncode == 0, result.stderr[-2000:]
