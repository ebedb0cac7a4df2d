"""`SoccerVectorEnv`: N soccer simulations as one Gymnasium `VectorEnv`.

  import gymnasium as gym, mjsoccer
  envs = gym.make_vec("mjsoccer/Shoot-v0", num_envs=64, vectorization_mode="vector_entry_point",
                      observation="features")

It steps the batched simulator (`mjsoccer.tasks.batched_env`; the rendered
one for ``observation="pixels"``) with the paper's nine actions, one per
control step or, with ``hold``, each held until the quantised state changes
(or the cap) as the tabular methods hold them. Rewards are the paper's
(section 5: 3 for a goal, -1 for each step in contact with the enemy in
shoot_avoid), plus, with ``shaping``, a potential-based shaping of each
decision on the true poses (`shaping_rewards` of
`mjsoccer.tasks.privileged.potentials`: simulation only). Without ``hold``,
``action_repeat`` makes each action last that many control steps. With
``with_privileged`` the true poses follow each observation, for an
asymmetric critic (`actor_inputs` columns are the agent's own). An
episode is one trial: it terminates with a goal and is truncated at
``time_limit_steps``, or where its physics faulted (MuJoCo
warned: ``infos["fault"]``; the simulation is placed anew for its next trial).

Autoreset is Gymnasium's same-step mode (``metadata["autoreset_mode"]``): an
ended sub-environment starts its next trial within the same `step`, which
returns the new trial's first observation, and ``infos["final_obs"]`` and
``infos["final_info"]`` hold the ended one's (masked by ``"_final_obs"``).
``final_info`` carries ``goal``, ``trial_steps``, ``collisions`` and ``fault``
of the trial. Every step's ``infos`` also has ``goal``, ``collision``,
``fault`` and ``control_steps`` (the control steps a held action lasted).

Trials are placed from seeds: after ``reset(seed=s)`` sub-environment i's
k-th trial is placed by ``[s, i, k]``, and every generator behind the
simulations restarts as a new env of seed ``s`` has it, so that a second
``reset(seed=s)`` repeats the first run exactly, as a fresh env does; with no
seed, from a fresh seed. Where each trial starts is ``mission_distance``'s
(random starts, or easy missions at that distance), or a ``starts`` object's:
``starts.start(i)`` gives the mission distance (or None) of sub-environment
i's next trial and ``starts.record(i, goal)`` hears how it ended; ``starts.abandon()``
at a reset forgets the trials that were running (a curriculum,
`mjsoccer.deeprl.learn.MissionCurriculum`).
"""

from __future__ import annotations

import dataclasses

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from gymnasium.vector import VectorEnv
from gymnasium.vector.utils import batch_space

from mjsoccer import paper
from mjsoccer.adapters.config import PRIVILEGED
from mjsoccer.adapters.config import AdapterConfig
from mjsoccer.gym_envs import check_can_step
from mjsoccer.learners import holding
from mjsoccer.learners import rewards as reward_weights
from mjsoccer.perception import features as feature_lib
from mjsoccer.perception import memory
from mjsoccer.tasks import privileged
from mjsoccer.tasks.vector import TrialStart


def make_inner_env(config: AdapterConfig, seed):
  """The simulator behind the adapter: batched (projected states) or, for
  pixels, rendered dm_control environments."""
  if config.observation == "pixels" or config.rendered:
    from mjsoccer import tasks
    from mjsoccer.tasks.vector import DmControlVectorEnv
    envs = [tasks.load(config.task, seed=[seed, index], image_width=config.image_width,
                       image_height=config.image_height, camera_fov_deg=config.camera_fov_deg,
                       time_limit_steps=config.time_limit_steps + 1)  # The adapter ends trials.
            for index in range(config.num_envs)]
    return DmControlVectorEnv(envs)
  from mjsoccer.tasks.batched_env import BatchedVectorEnv
  from mjsoccer.tasks.memory_env import with_memory
  env = BatchedVectorEnv(config.task, config.num_envs, seed=seed, nthread=config.nthread,
                         image_width=config.image_width, image_height=config.image_height,
                         camera_fov_deg=config.camera_fov_deg, max_hold_steps=config.max_hold_steps,
                         with_features=config.observation == "features")
  return with_memory(env, config.design)


def single_observation_space(config: AdapterConfig) -> spaces.Space:
  """One simulation's observation space, with the true poses appended where
  ``config.with_privileged`` (`privileged_columns` of it)."""
  space = _own_observation_space(config)
  if not config.with_privileged:
    return space
  truth = _true_pose_space()
  return spaces.Box(np.concatenate([space.low, truth.low]),
                    np.concatenate([space.high, truth.high]), dtype=np.float32)


def _true_pose_space() -> spaces.Box:
  return spaces.Box(-4.0, 4.0, (PRIVILEGED_FIELDS,), np.float32)


def actor_inputs(config: AdapterConfig) -> int:
  """The columns of an observation that are the agent's own (not the
  appended true poses)."""
  return int(np.prod(_own_observation_space(config).shape))


def _own_observation_space(config: AdapterConfig) -> spaces.Space:
  n_states = memory.space_size(config.space)
  if config.observation == "state":
    return spaces.Discrete(n_states)
  if config.observation == "onehot":
    return spaces.Box(0.0, 1.0, (n_states,), np.float32)
  if config.observation == "features":
    return spaces.Box(0.0, 1.0, (len(feature_lib.VECTOR_FIELDS),), np.float32)
  if config.observation == PRIVILEGED:
    return _true_pose_space()
  return spaces.Box(0, 255, (config.image_height, config.image_width, 3), np.uint8)


PRIVILEGED_FIELDS = len(privileged.FIELDS)
"""The true poses' columns, appended by ``with_privileged``."""
FINAL_INFO = ("goal", "trial_steps", "collisions", "fault")
"""What ``infos["final_info"]`` holds of an ended trial."""
_ENEMY_COLUMNS = [i for i, name in enumerate(feature_lib.VECTOR_FIELDS) if name.startswith("enemy_")]
_PRIVILEGED_ENEMY_COLUMNS = [i for i, name in enumerate(privileged.FIELDS)
                             if name.startswith("enemy_")]


class SoccerVectorEnv(VectorEnv):
  """N soccer trials at once (module doc); ``**options`` are `AdapterConfig`'s fields."""

  metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

  def __init__(self, task: str = "shoot", num_envs: int = 64, *, starts=None, **options):
    self.config = AdapterConfig(task=task, num_envs=num_envs, **options)
    self.starts = starts
    self.num_envs = self.config.num_envs
    self.render_mode = None
    self.single_observation_space = single_observation_space(self.config)
    self.single_action_space = spaces.Discrete(paper.NUM_ACTIONS)
    self.observation_space = batch_space(self.single_observation_space, self.num_envs)
    self.action_space = batch_space(self.single_action_space, self.num_envs)
    self._weights = reward_weights.TASK_REWARDS[self.config.task]
    self._env = None
    self._seed: int | None = None
    self._episodes = np.zeros(self.num_envs, np.int64)  # Trials started per sub-env.
    self._steps = np.zeros(self.num_envs, np.int64)  # Control steps of the running trial.
    self._collisions = np.zeros(self.num_envs, np.int64)
    self._prior = None if not self.config.prior_table else prior_actions(self.config)

  # --- Gymnasium's API ------------------------------------------------------------

  def reset(self, *, seed: int | None = None, options: dict | None = None):
    """Starts a trial in every sub-environment; ``options`` may set
    ``mission_distance`` (m, or None) for the trials from now on."""
    if options and set(options) - {"mission_distance"}:
      raise ValueError(f"unknown reset options {sorted(set(options) - {'mission_distance'})}; "
                       "the one option is mission_distance")
    if options and "mission_distance" in options:
      if self.starts is not None:
        raise ValueError("reset option mission_distance: this env's starts object places its "
                         "trials; make the env without starts to set the distance")
      self.config = dataclasses.replace(self.config,
                                        mission_distance=options["mission_distance"])
    if seed is None:
      seed = int(np.random.SeedSequence().generate_state(1)[0])
    self._seed = int(seed)
    if self._env is None:
      self._env = make_inner_env(self.config, [self._seed, 0])
    else:  # As if newly made with this seed: a second reset(seed=s) repeats the first.
      self._env.reseed([self._seed, 0])
    self._episodes[:] = 0
    if self.starts is not None:
      self.starts.abandon()  # The trials that were running end unrecorded.
    ids = np.arange(self.num_envs)
    self._start(ids)
    return self._observations(), {}

  def step(self, actions):
    if self._env is None:
      raise RuntimeError("call reset() before step()")
    actions = np.asarray(actions, np.int64).reshape(-1)
    if actions.shape != (self.num_envs,) or actions.min() < 0 or actions.max() >= paper.NUM_ACTIONS:
      raise ValueError(f"actions must be {self.num_envs} integers in 0..{paper.NUM_ACTIONS - 1}, "
                       f"got {np.asarray(actions).tolist()[:8]}...")
    rewards, goal, collision, fault, taken = self._advance(actions)
    terminated = goal
    truncated = ~goal & ((self._steps >= self.config.time_limit_steps) | fault)
    infos: dict = {"goal": goal, "collision": collision, "fault": fault, "control_steps": taken}
    ended = np.flatnonzero(terminated | truncated)
    if ended.size:
      final_obs = self._observations()
      for index in ended.tolist():
        infos = self._add_info(infos, {
            "final_obs": final_obs[index],
            "final_info": {"goal": bool(goal[index]), "trial_steps": int(self._steps[index]),
                           "collisions": int(self._collisions[index]),
                           "fault": bool(fault[index])}}, index)
      if self.starts is not None:
        for index in ended.tolist():
          self.starts.record(index, bool(goal[index]))
      self._start(ended)
    return self._observations(), rewards, terminated, truncated, infos

  def close_extras(self, **kwargs) -> None:
    if self._env is not None:
      self._env.close()
      self._env = None

  # --- Inside -----------------------------------------------------------------------

  def _start(self, ids: np.ndarray) -> None:
    starts = [TrialStart(seed=[self._seed, int(i), int(self._episodes[i])],
                         mission_distance=(self.config.mission_distance if self.starts is None
                                           else self.starts.start(int(i))))
              for i in ids.tolist()]
    self._env.start_trials(ids, starts)
    self._episodes[ids] += 1
    self._steps[ids] = self._collisions[ids] = 0

  def _advance(self, actions):
    """One control step, or with ``hold`` as many as each action lasts: the
    trial loop's hold rule (`holding.HeldActions`: until the state changes
    or the cap), or to the trial's end. Returns each action's summed rewards,
    whether it scored, touched the enemy or faulted, and its control steps."""
    n = self.num_envs
    # A held action's reward is the plain sum of its control steps' (the agent's
    # library discounts per decision), whatever the tabular runs' default is.
    hold = self.config.hold
    holds = holding.HeldActions(n, self.config.max_hold_steps if hold else self.config.action_repeat,
                                discounting=holding.DISCOUNTING_DECISION)
    unchanging = np.zeros(n, np.int64)  # A repeated action lasts its count, whatever is seen.
    decided_in = (self._env.observe()[self.config.key] if hold or self._prior is not None
                  else unchanging)
    holds.start(np.ones(n, bool), decided_in if hold else unchanging, actions)
    goal = np.zeros(n, bool)
    collision = np.zeros(n, bool)
    fault = np.zeros(n, bool)
    if self.config.shaping != "none":
      before = privileged.potentials(self._env.physics.poses(), self.config.shaping)
    while holds.active.any():
      running = holds.active.copy()
      result = self._env.step(holds.action, running)
      hit_goal, hit = result.goal & running, result.collision & running
      holds.tick(self._weights[0] * hit_goal + self._weights[1] * hit)
      goal |= hit_goal
      collision |= hit
      if result.fault is not None:
        fault |= result.fault & running
      self._collisions += hit
      self._steps += running
      holds.drop(running & (goal | fault | (self._steps >= self.config.time_limit_steps)
                            | holds.needs_decision(result.states[self.config.key] if hold
                                                   else unchanging)))
    rewards = holds.hold_return
    if self._prior is not None:  # The imitation penalty, as a reward for agreeing.
      rewards = rewards + self.config.prior_bonus * (actions == self._prior[decided_in])
    if self.config.shaping != "none":  # A simulation steps only while its action lasts.
      after = privileged.potentials(self._env.physics.poses(), self.config.shaping)
      rewards = rewards + shaping_rewards(before, after, goal, fault, self.config.shaping_gamma)
    return rewards.astype(np.float32), goal, collision, fault, holds.steps.copy()

  def _observations(self) -> np.ndarray:
    return observe(self.config, self._env)


def prior_actions(config: AdapterConfig) -> np.ndarray:
  """The greedy action of ``config.prior_table`` in each of the design's S^g
  states (the table's space must be the one the agent's states are in)."""
  from mjsoccer.learners import qtable_io
  table = qtable_io.load_qtable(config.prior_table,
                                expected_space=memory.space_name("g", config.design))
  return np.asarray(table.values).argmax(axis=1)


def shaping_rewards(before: np.ndarray, after: np.ndarray, terminal: np.ndarray,
                    fault: np.ndarray, gamma: float) -> np.ndarray:
  """Potential-based shaping of one decision per simulation (Ng et al.
  1999): ``gamma * after - before``, the potential after the decision taken
  as 0 where it ended the trial (``terminal``: a goal), and no shaping over a
  faulted step. With ``gamma`` the agent's discount per decision it leaves
  the agent's best policy as it was; the adapter's default, 1, is the
  potential's plain change, which with potentials below 0 (every one of
  `mjsoccer.tasks.privileged.SHAPINGS` but near the goal) also costs each
  decision (1 - the agent's gamma) times the potential's size: a push to end
  sooner, where the agent's own gamma pays each decision to go on."""
  shaped = np.where(terminal, 0.0, gamma * after) - before
  return np.where(fault, 0.0, shaped)


def observe(config: AdapterConfig, env) -> np.ndarray:
  """The observations of every simulation of ``env`` (`make_inner_env`'s) as
  ``config`` makes them: the batch of `single_observation_space`."""
  own = _own_observations(config, env)
  if not config.with_privileged:
    return own
  return np.concatenate([own, _true_poses(config, env)], axis=1)  # For a critic.


def _true_poses(config: AdapterConfig, env) -> np.ndarray:
  """`privileged.privileged_observations` of ``env``'s simulations (a
  teacher's or a critic's, simulated), without the enemy in shoot's view."""
  vectors = privileged.privileged_observations(env.physics.poses())
  if config.viewed_task == "shoot":
    vectors[:, _PRIVILEGED_ENEMY_COLUMNS] = 0.0  # As a shoot agent's features: no enemy.
  return vectors


def _own_observations(config: AdapterConfig, env) -> np.ndarray:
  kind = config.observation
  if kind == PRIVILEGED:
    return _true_poses(config, env)
  if kind == "pixels":
    return np.stack([obs["pixels"] for obs in env.observations]).astype(np.uint8)
  if kind == "features":
    vectors = (rendered_feature_vectors(env) if config.rendered
               else env.feature_vectors())
    if config.viewed_task == "shoot":
      vectors[:, _ENEMY_COLUMNS] = 0.0  # Shoot has no enemy: its agent never saw one.
    return vectors
  states = env.observe()[config.key]
  if kind == "state":
    return states.astype(np.int64)
  onehot = np.zeros((len(states), memory.space_size(config.space)), np.float32)
  onehot[np.arange(len(states)), states] = 1.0
  return onehot


def rendered_feature_vectors(env) -> np.ndarray:
  """The camera's features of every rendered simulation (`DmControlVectorEnv`),
  from its last perceived image, scaled as the batched env's are."""
  scenes = [e.task.last_percept.features for e in env.envs]
  return feature_lib.feature_vectors(feature_lib.FeatureBatch.from_scenes(scenes))


class SoccerEnv(gymnasium.Env):
  """One simulation of `SoccerVectorEnv` as a plain Gymnasium `Env` (no
  autoreset: an ended trial's last observation is returned, then `reset`
  starts the next), for tools that take a single env, such as the checkers of
  Gymnasium and Stable-Baselines3 (``gymnasium.utils.env_checker.check_env``,
  ``stable_baselines3.common.env_checker.check_env``). A `step` before the
  first `reset`, or after a trial has ended, raises
  ``gymnasium.error.ResetNeeded``, as Gymnasium's ``OrderEnforcing`` does
  before a first reset: it would otherwise act in the next trial unseen."""

  metadata = {"render_modes": []}

  def __init__(self, task: str = "shoot", **options):
    self._vector = SoccerVectorEnv(task, 1, **options)
    self.observation_space = self._vector.single_observation_space
    self.action_space = self._vector.single_action_space
    self._needs_reset = True

  def reset(self, *, seed: int | None = None, options: dict | None = None):
    super().reset(seed=seed)
    if seed is None:
      seed = int(self.np_random.integers(2**31))
    observations, _ = self._vector.reset(seed=seed, options=options)
    self._needs_reset = False
    return observations[0], {}

  def step(self, action):
    check_can_step(self._needs_reset)
    observations, rewards, terminated, truncated, infos = self._vector.step([int(action)])
    info = {"goal": bool(infos["goal"][0]), "collision": bool(infos["collision"][0]),
            "control_steps": int(infos["control_steps"][0])}
    if terminated[0] or truncated[0]:
      self._needs_reset = True
      return infos["final_obs"][0], float(rewards[0]), bool(terminated[0]), bool(truncated[0]), info
    return observations[0], float(rewards[0]), False, False, info

  def close(self) -> None:
    self._vector.close()
