"""The batched simulator as Gymnasium's and Stable-Baselines3's vector envs."""

import warnings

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
  longer = SoccerVectorEnv("shoot", 3, observation="features", time_limit_steps=6)
  env.reset(seed=2)
  longer.reset(seed=2)  # The same trials, one step longer: its step 5 is the ended trial's last.
  for _ in range(4):
    _, _, terminated, truncated, infos = env.step([0, 0, 0])  # Backward: no goal.
    longer.step([0, 0, 0])
    assert not (terminated | truncated).any() and "final_obs" not in infos
  observations, rewards, terminated, truncated, infos = env.step([0, 0, 0])
  last = longer.step([0, 0, 0])[0]
  assert truncated.all() and not terminated.any() and infos["_final_obs"].all()
  assert infos["final_info"]["trial_steps"].tolist() == [5, 5, 5]
  assert np.array_equal(np.stack(infos["final_obs"]), last)
  assert not np.array_equal(observations, last)
  # The observations returned are the second trials' first: placed by [2, i, 1].
  second = SoccerVectorEnv("shoot", 3, observation="features")
  second.reset(seed=2)
  second._episodes[:] = 1
  second._start(np.arange(3))
  assert np.array_equal(observations, second._observations())
  assert env.metadata["autoreset_mode"] == gym.vector.AutoresetMode.SAME_STEP


def test_a_physics_fault_truncates_its_trial_alone_and_the_next_one_starts():
  env = SoccerVectorEnv("shoot", 3, observation="features")
  env.reset(seed=0)
  env.step([0, 0, 0])
  env._env.physics.batch.bind("qvel")[1, 0] = np.inf  # Simulation 1 diverges.
  observations, rewards, terminated, truncated, infos = env.step([0, 0, 0])
  assert infos["fault"].tolist() == [False, True, False] and not terminated.any()
  assert truncated.tolist() == [False, True, False] and infos["_final_obs"].tolist() == [
      False, True, False]
  assert infos["final_info"]["fault"][1] and infos["final_info"]["trial_steps"][1] == 2
  assert env.single_observation_space.contains(infos["final_obs"][1]) and rewards[1] == 0.0
  _, _, _, truncated, infos = env.step([0, 0, 0])  # Its next trial runs; the others go on.
  assert not truncated.any() and not infos["fault"].any()


def _run(reset, step, num_envs, steps):
  """Everything a run returns: the first observations, then each step's
  observations, rewards, ends and final observations, for seeded random actions."""
  rows = [reset()]
  for actions in np.random.default_rng(0).integers(paper.NUM_ACTIONS, size=(steps, num_envs)):
    observations, rewards, terminated, truncated, infos = step(actions)
    rows += [observations, rewards, terminated, truncated,
             np.stack(infos["final_obs"]) if "final_obs" in infos else None]
  return rows


def _same(first, second) -> bool:
  return len(first) == len(second) and all(
      (a is None and b is None) or (a is not None and b is not None and np.array_equal(a, b))
      for a, b in zip(first, second))


def _vector_run(env, seed, steps):
  return _run(lambda: env.reset(seed=seed)[0], env.step, env.num_envs, steps)


SEEDED_CASES = [pytest.param(task, dict(observation=observation), 150, id=f"{task}-{observation}",
                             marks=[] if (task, observation) == ("shoot_avoid", "state")
                             else pytest.mark.slow)
                for task in ("shoot", "avoid", "shoot_avoid")
                for observation in ("state", "onehot", "features")] + [
    pytest.param("shoot_avoid", dict(observation="state", design="clock_near", hold=True), 30,
                 id="shoot_avoid-memory-held", marks=pytest.mark.slow)]


@pytest.mark.parametrize("task, options, steps", SEEDED_CASES)
def test_a_second_reset_with_the_seed_repeats_the_run_as_a_fresh_env_does(task, options, steps):
  # The trials end and restart (80 control steps each) and the enemy draws its coins.
  env = SoccerVectorEnv(task, 4, time_limit_steps=80, **options)
  first = _vector_run(env, 5, steps)
  other = _vector_run(env, 6, 20)
  again = _vector_run(env, 5, steps)
  fresh = _vector_run(SoccerVectorEnv(task, 4, time_limit_steps=80, **options), 5, steps)
  assert _same(first, again) and _same(first, fresh)
  assert not _same(first[:len(other)], other)
  assert any(row is not None for row in first[5::5])  # Trials ended within the run.


@pytest.mark.slow
def test_a_second_reset_with_the_seed_repeats_the_rendered_run():
  env = SoccerVectorEnv("shoot_avoid", 2, observation="pixels", time_limit_steps=12)
  first = _vector_run(env, 5, 30)
  _vector_run(env, 6, 5)
  again = _vector_run(env, 5, 30)
  assert _same(first, again)
  assert _same(first, _vector_run(SoccerVectorEnv("shoot_avoid", 2, observation="pixels",
                                                  time_limit_steps=12), 5, 30))
  env.close()


@pytest.mark.parametrize("task", [pytest.param("shoot", marks=pytest.mark.slow), "shoot_avoid"])
def test_the_single_and_the_sb3_envs_repeat_a_seed_too(task):
  def single_run(env, seed):
    def step(actions):
      observation, reward, terminated, truncated, _ = env.step(int(actions[0]))
      if terminated or truncated:
        observation = env.reset()[0]  # Unseeded: the stream goes on, as the seed set it.
      return observation, reward, terminated, truncated, {}
    return _run(lambda: env.reset(seed=seed)[0], step, 1, 150)

  single = SoccerEnv(task, observation="features", time_limit_steps=60)
  first = single_run(single, 5)
  single_run(single, 6)
  assert _same(first, single_run(single, 5))
  assert _same(first, single_run(SoccerEnv(task, observation="features", time_limit_steps=60), 5))

  def sb3_run(venv, seed):
    def reset():
      venv.seed(seed)
      return venv.reset()

    def step(actions):
      observations, rewards, dones, infos = venv.step(actions)
      ended = [info["terminal_observation"] for info in infos if "terminal_observation" in info]
      return observations, rewards, dones, None, {"final_obs": ended} if ended else {}
    return _run(reset, step, venv.num_envs, 150)

  venv = SoccerSB3VecEnv(task, 3, observation="state", time_limit_steps=60)
  first = sb3_run(venv, 5)
  sb3_run(venv, 6)
  assert _same(first, sb3_run(venv, 5))
  assert _same(first, sb3_run(SoccerSB3VecEnv(task, 3, observation="state", time_limit_steps=60),
                              5))


class AlternateStarts:
  """A `starts` object: easy missions (0.3 m) in the even sub-environments,
  random starts in the odd ones."""

  def start(self, index):
    return 0.3 if index % 2 == 0 else None

  def record(self, index, goal):
    pass

  def abandon(self):
    pass


@pytest.mark.slow
def test_a_goal_pays_three_and_ends_the_trial_and_each_step_in_contact_costs_one():
  env = SoccerVectorEnv("shoot_avoid", 16, observation="state", starts=AlternateStarts(),
                        time_limit_steps=100)
  env.reset(seed=3)
  returns, contacts = np.zeros(16), np.zeros(16, np.int64)
  goals = touched = 0
  for _ in range(300):  # Straight ahead: the near balls go in, the enemy meets the others.
    _, rewards, terminated, truncated, infos = env.step(np.full(16, FORWARD))
    assert np.array_equal(rewards, 3.0 * infos["goal"] - 1.0 * infos["collision"])
    assert np.array_equal(terminated, infos["goal"]) and (infos["control_steps"] == 1).all()
    returns += rewards
    contacts += infos["collision"]
    goals += int(infos["goal"].sum())
    touched += int(infos["collision"].sum())
    for index in np.flatnonzero(terminated | truncated).tolist():
      final = {key: value[index] for key, value in infos["final_info"].items()}
      assert final["collisions"] == contacts[index]  # The trial counted each contact step.
      assert returns[index] == 3.0 * final["goal"] - final["collisions"]
      returns[index] = contacts[index] = 0
  assert goals > 0 and touched > 0  # Both events happened, so both prices were checked.


@pytest.mark.slow
def test_a_held_action_lasts_until_the_state_changes_or_the_cap_and_pays_its_steps_rewards():
  # A constant action, held or not, drives the same trials; the unheld run's
  # control steps then show where each hold had to end and what it earned.
  n, cap, decisions = 8, 30, 15
  options = dict(observation="state", starts=AlternateStarts(), time_limit_steps=100)
  held = SoccerVectorEnv("shoot_avoid", n, hold=True, max_hold_steps=cap, **options)
  steps = SoccerVectorEnv("shoot_avoid", n, **options)
  held.reset(seed=4)
  trace = [steps.reset(seed=4)[0]]  # trace[t]: the states after t control steps.
  rewards, ends = [], []
  for _ in range(decisions * cap):
    observations, reward, terminated, truncated, _ = steps.step(np.full(n, FORWARD))
    trace.append(observations)
    rewards.append(reward)
    ends.append(terminated | truncated)
  trace, rewards, ends = np.stack(trace), np.stack(rewards), np.stack(ends)
  position = np.zeros(n, np.int64)
  paid_contacts = False
  for _ in range(decisions):
    after, reward, terminated, truncated, infos = held.step(np.full(n, FORWARD))
    for i in range(n):
      start, k = position[i], int(infos["control_steps"][i])
      span = slice(start, start + k)
      assert reward[i] == rewards[span, i].sum()
      paid_contacts |= bool((rewards[span, i] < 0).any())
      # No earlier step ended the hold, and its last step had to.
      unchanged = trace[start + 1:start + k, i] == trace[start, i]
      assert unchanged.all() and not ends[start:start + k - 1, i].any()
      assert ends[start + k - 1, i] or trace[start + k, i] != trace[start, i] or k == cap
      assert (terminated[i] | truncated[i]) == ends[start + k - 1, i]
      position[i] += k
    assert np.array_equal(after, trace[position, np.arange(n)])
  assert paid_contacts and (position > decisions).all()


def test_make_vec_builds_the_batched_env_and_episode_statistics_follow():
  envs = gym.make_vec("mjsoccer/Shoot-v0", num_envs=4, vectorization_mode="vector_entry_point",
                      observation="features", time_limit_steps=20)
  assert isinstance(envs, SoccerVectorEnv) and envs.num_envs == 4
  recorded = RecordEpisodeStatistics(envs)
  recorded.reset(seed=0)
  for _ in range(20):
    *_, infos = recorded.step(recorded.action_space.sample())
  assert infos["episode"]["l"].tolist() == [20] * 4


CHECKED_CASES = [(task, observation) for task in ("shoot", "avoid", "shoot_avoid")
                 for observation in ("state", "onehot", "features")] + [("shoot_avoid", "pixels")]


@pytest.mark.parametrize("task, observation", CHECKED_CASES)
def test_the_single_env_view_passes_the_libraries_checkers_with_warnings_as_errors(task,
                                                                                 observation):
  with warnings.catch_warnings():
    warnings.simplefilter("error")
    gym_check_env(SoccerEnv(task, observation=observation, time_limit_steps=40),
                  skip_render_check=True)
    sb3_check_env(SoccerEnv(task, observation=observation, time_limit_steps=40))


def test_the_sb3_vec_env_reports_ends_as_sb3_expects():
  venv = VecMonitor(SoccerSB3VecEnv("shoot", 3, observation="features", time_limit_steps=6))
  longer = SoccerVectorEnv("shoot", 3, observation="features", time_limit_steps=7)
  venv.seed(7)
  first = venv.reset()
  longer.reset(seed=7)
  assert first.shape == (3, len(features.VECTOR_FIELDS))
  for _ in range(6):
    venv.step_async(np.zeros(3, np.int64))
    observations, rewards, dones, infos = venv.step_wait()
    last = longer.step(np.zeros(3, np.int64))[0]
  assert dones.all() and rewards.dtype == np.float32
  for index, info in enumerate(infos):
    assert info["TimeLimit.truncated"] and not info["goal"] and not info["fault"]
    assert np.array_equal(info["terminal_observation"], last[index])  # The ended trial's last.
    assert info["episode"]["l"] == info["trial_steps"] == 6 and info["control_steps"] == 1
  venv.seed(7)
  assert np.array_equal(venv.reset(), first)  # seed() takes effect at the next reset.


def test_sb3_options_reach_the_next_reset_or_are_refused_naming_the_fix():
  venv = SoccerSB3VecEnv("shoot", 3, observation="features")
  easy = SoccerVectorEnv("shoot", 3, observation="features", mission_distance=0.3)
  venv.seed(1)
  random_starts = venv.reset()
  venv.seed(1)
  venv.set_options({"mission_distance": 0.3})
  assert np.array_equal(venv.reset(), easy.reset(seed=1)[0])
  assert not np.array_equal(random_starts, easy.reset(seed=1)[0])
  assert venv.env.config.mission_distance == 0.3 and venv._options == [{}] * 3  # Used once.
  with pytest.raises(ValueError, match="one set of options.*set_options"):
    venv.set_options([{"mission_distance": 0.3}, {}, {}])
  with pytest.raises(ValueError, match=r"unknown reset options \['distance'\]"):
    venv.set_options({"distance": 0.3})
  assert venv._options == [{}] * 3  # A refused set leaves none for the next reset.
  with pytest.raises(ValueError, match="starts object places its trials"):
    SoccerVectorEnv("shoot", 2, starts=CountingStarts()).reset(options={"mission_distance": 0.3})


def test_sb3_attributes_and_methods_are_each_sub_environments_or_refused_naming_the_call():
  with warnings.catch_warnings():
    warnings.simplefilter("error")  # SB3 finds render_mode without warning.
    venv = SoccerSB3VecEnv("shoot_avoid", 3, observation="onehot", mission_distance=0.4)
  assert venv.get_attr("observation_space") == [venv.env.single_observation_space] * 3
  assert venv.get_attr("action_space", indices=1) == [gym.spaces.Discrete(paper.NUM_ACTIONS)]
  assert venv.get_attr("mission_distance", indices=[0, 2]) == [0.4, 0.4]
  assert venv.env_method("get_wrapper_attr", "index") == [0, 1, 2]
  assert venv.env_method("render", indices=[2]) == [None] and venv.render_mode is None
  assert venv.has_attr("task") and not venv.has_attr("lives")
  with pytest.raises(AttributeError, match=r"no 'reset' of its own.*call venv.reset\(\)"):
    venv.env_method("reset")
  with pytest.raises(AttributeError, match="belongs to the whole simulator.*venv.env.starts"):
    venv.get_attr("starts")
  with pytest.raises(AttributeError, match=r"set_options\(\{'mission_distance': d\}\)"):
    venv.set_attr("mission_distance", 0.2)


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


def test_a_prior_table_pays_each_decision_that_takes_its_action_in_its_state(tmp_path):
  from mjsoccer.learners import qtable_io
  table_action = 3
  values = np.zeros((memory.space_size("g@clock_near"), paper.NUM_ACTIONS))
  values[:, table_action] = 1.0
  path = tmp_path / "qg@clock_near_seed0.npz"
  qtable_io.save_qtable(path, values, space="g@clock_near", seed=0, hyperparameters={})
  options = dict(observation="privileged", action_repeat=4, time_limit_steps=50)
  plain = SoccerVectorEnv("shoot", 4, **options)
  prior = SoccerVectorEnv("shoot", 4, design="clock_near", prior_table=str(path),
                          prior_bonus=0.25, **options)
  plain.reset(seed=3)
  prior.reset(seed=3)
  actions = [table_action, 5, table_action, 5]
  for _ in range(3):  # The same simulations; only the reward of agreeing differs.
    seen, paid, *_ = plain.step(actions)
    seen_prior, paid_prior, *_ = prior.step(actions)
    assert np.array_equal(seen, seen_prior)
    assert np.allclose(paid_prior - paid, [0.25, 0.0, 0.25, 0.0])
  with pytest.raises(ValueError, match="go together"):
    SoccerVectorEnv("shoot", 2, observation="privileged", prior_table=str(path))
