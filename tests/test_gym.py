"""The Gymnasium registrations pass Gymnasium's own environment checker."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from mjsoccer import gym_envs


@pytest.mark.slow
@pytest.mark.parametrize("gym_id", list(gym_envs.GYM_IDS))
def test_check_env_passes_with_warnings_as_errors(gym_id):
  env = gym.make(gym_id, time_limit_steps=30)
  with warnings.catch_warnings():
    warnings.simplefilter("error")
    check_env(env.unwrapped, skip_render_check=True)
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
