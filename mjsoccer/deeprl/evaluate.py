"""`test_seed`: a trained agent on Table 1's common trials, deterministically.

The tests are `mjsoccer.train`'s: trial i placed by ``[eval_seed, i]`` in
shoot_avoid against the paper's enemy, from random starts ("main") and from
easy missions ("easy"), on the batched simulator, each trial up to
``time_limit_steps``. With ``test_sampling`` the agent samples its actions,
trial t from a generator of its own, so that its draws do not depend on
which simulation runs it. An agent trained in shoot sees shoot's view (its
state space, and features without the enemy), as only_qg does. Actions are
the policy's most probable (``deterministic=True``); a recurrent policy's
memory starts empty at each trial. An asymmetric actor-critic's actor acts on
its own observation alone, NaN where the critic's true poses were.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjsoccer.adapters.config import AdapterConfig
from mjsoccer.adapters.gym_vector import PRIVILEGED_FIELDS
from mjsoccer.adapters.gym_vector import make_inner_env
from mjsoccer.adapters.gym_vector import observe
from mjsoccer.deeprl import agents
from mjsoccer.deeprl import asymmetric
from mjsoccer.deeprl.config import DeepArgs
from mjsoccer.rollout import greedy
from mjsoccer.training import evaluation
from mjsoccer.training import tables

TESTS = {"main": None}
"""Test sets and their mission distances; "easy" adds --easy-eval-distance."""


def tests(args: DeepArgs) -> dict[str, float | None]:
  """The test sets of a run: random starts, and easy missions if asked."""
  found = dict(TESTS)
  if args.easy_eval_distance is not None:
    found["easy"] = args.easy_eval_distance
  return found


def test_config(args: DeepArgs, trials: int) -> AdapterConfig:
  return AdapterConfig(task="shoot_avoid", num_envs=min(64, trials), observation=args.observation,
                       design=args.design, hold=args.hold, max_hold_steps=args.max_hold_steps,
                       time_limit_steps=args.time_limit_steps,
                       view=args.task if args.task != "shoot_avoid" else None)


def test_seed(args: DeepArgs, model_path, seed: int, distance: float | None) -> list[dict]:
  """Seed ``seed``'s agent (saved at ``model_path``) on the common trials: one
  outcome dict per trial."""
  import torch
  torch.set_num_threads(args.torch_threads)
  model = agents.load_model(args, model_path, env=None)
  config = test_config(args, args.test_trials)
  env = make_inner_env(config, seed=[args.eval_seed, seed, evaluation.TIE_SALT])
  outcomes = play(args, model, config, env, trials=args.test_trials, placement_seed=args.eval_seed,
                  distance=distance)
  env.close()
  return [dataclasses.asdict(o) for o in outcomes]


def play(args: DeepArgs, model, config: AdapterConfig, env, *, trials: int, placement_seed: int,
         distance: float | None) -> tuple:
  """``model`` acting deterministically (or, with ``args.test_sampling``, as
  its policy samples, trial i from its own generator) on trials
  0..trials-1 of ``env``, trial i placed by ``[placement_seed, i]``; the
  outcomes in trial order. It draws from no shared random generator, so it
  may run in the middle of training."""
  recurrent = args.algo == "recurrent_ppo"
  memory_state = None
  if recurrent:
    layers, size = model.policy.lstm_actor.num_layers, model.policy.lstm_actor.hidden_size
    memory_state = (np.zeros((layers, env.num_envs, size), np.float32),
                    np.zeros((layers, env.num_envs, size), np.float32))
  fresh = np.ones(env.num_envs, bool)
  repeat = Repeats(env.num_envs, args.action_repeat)
  draws: list = [None] * env.num_envs  # Each trial's own generator, where the policy samples.

  def on_start(index, trial):
    fresh[index] = True
    repeat.restart(index)
    if args.test_sampling:
      draws[index] = np.random.default_rng([placement_seed, trial, SAMPLING_SALT])

  def decide(all_states, decision, ids):
    return repeat.actions(ids, choose)

  def choose(ids):
    observations = observe(config, env)[ids]
    if args.critic == "privileged":  # The robot has no true poses: NaN where they were.
      observations = asymmetric.student_observations(observations, PRIVILEGED_FIELDS)
    if args.test_sampling:
      return _sampled(ids, observations)
    if not recurrent:
      actions, _ = model.predict(observations, deterministic=True)
      return np.asarray(actions, np.int64).reshape(-1)
    hidden, cell = memory_state
    actions, (new_hidden, new_cell) = model.predict(
        observations, state=(hidden[:, ids], cell[:, ids]), episode_start=fresh[ids],
        deterministic=True)
    hidden[:, ids], cell[:, ids] = new_hidden, new_cell
    fresh[ids] = False
    return np.asarray(actions, np.int64).reshape(-1)

  def _sampled(ids, observations):
    if not recurrent:
      probabilities, _ = action_probabilities(model.policy, observations)
    else:
      hidden, cell = memory_state
      probabilities, (new_hidden, new_cell) = action_probabilities(
          model.policy, observations, (hidden[:, ids], cell[:, ids]), fresh[ids])
      hidden[:, ids], cell[:, ids] = new_hidden.numpy(), new_cell.numpy()
      fresh[ids] = False
    return sample_actions(probabilities, np.array([draws[i].random() for i in ids.tolist()]))

  return greedy.run_common_trials(
      env, key=config.key, decide=decide, trials=trials, seed=placement_seed,
      max_hold_steps=args.max_hold_steps if args.hold else 1,
      time_limit_steps=args.time_limit_steps, mission_distance=distance, on_start=on_start)


def action_probabilities(policy, observations: np.ndarray, memory=None, starts=None):
  """(N, actions) probabilities of SB3 ``policy`` on ``observations``, and
  None; a recurrent policy's from its ``memory`` of these N ((hidden, cell),
  arrays or tensors) and their episode ``starts``, and its memory after (tensors)."""
  import torch
  obs = torch.as_tensor(observations, dtype=torch.float32)
  with torch.no_grad():
    if memory is None:
      return policy.get_distribution(obs).distribution.probs.numpy(), None
    distribution, after = policy.get_distribution(
        obs, tuple(torch.as_tensor(m) for m in memory),
        torch.as_tensor(starts, dtype=torch.float32))
    return distribution.distribution.probs.numpy(), after


def sample_actions(probabilities: np.ndarray, uniforms: np.ndarray) -> np.ndarray:
  """One action per row of (N, actions) ``probabilities``, by inverting its
  cumulative distribution at (N,) ``uniforms`` in [0, 1)."""
  cumulative = probabilities.cumsum(axis=1)
  chosen = (uniforms[:, None] * cumulative[:, -1:] > cumulative).sum(axis=1)
  return np.minimum(chosen, probabilities.shape[1] - 1).astype(np.int64)


SAMPLING_SALT = 7_777
"""A sampling test's trial t draws its actions from [placement seed, t, SAMPLING_SALT]."""


class Repeats:
  """Each simulation's action repeated for ``count`` control steps from its
  trial's first, as the adapter's ``action_repeat`` does in training."""

  def __init__(self, num_envs: int, count: int):
    self.count = count
    self.action = np.zeros(num_envs, np.int64)
    self.age = np.zeros(num_envs, np.int64)

  def restart(self, index: int) -> None:
    self.age[index] = 0

  def actions(self, ids: np.ndarray, choose) -> np.ndarray:
    """The actions of ``ids`` this control step: new ones from ``choose(ids)``
    where their last has lasted ``count`` steps (or a trial starts)."""
    ids = np.asarray(ids)
    due = ids[self.age[ids] % self.count == 0]
    if due.size:
      self.action[due] = choose(due)
    self.age[ids] += 1
    return self.action[ids].copy()


class GreedyCurve:
  """The learning curve's test: at each checkpoint the agent acts
  as the tests do on ``greedy_trials`` held-out trials of its training task,
  from random starts and from easy missions at the easy test's distance,
  placed as `mjsoccer.train`'s greedy curves are (``eval_seed`` +
  `tables.GREEDY_SEED_OFFSET`)."""

  def __init__(self, args: DeepArgs, seed: int):
    self.args = args
    self.config = AdapterConfig(task=args.task, num_envs=min(64, args.greedy_trials),
                                observation=args.observation, design=args.design,
                                hold=args.hold, max_hold_steps=args.max_hold_steps,
                                time_limit_steps=args.time_limit_steps)
    self.env = make_inner_env(self.config,
                              seed=[args.eval_seed + tables.GREEDY_SEED_OFFSET, seed])
    self.tests = {"greedy_shoot_rate": None}
    if args.easy_eval_distance is not None:
      self.tests["greedy_easy_shoot_rate"] = args.easy_eval_distance

  def point(self, model) -> dict:
    """``greedy_shoot_rate`` (random starts) and ``greedy_easy_shoot_rate`` (%)."""
    point = {}
    for name, distance in self.tests.items():
      outcomes = play(self.args, model, self.config, self.env, trials=self.args.greedy_trials,
                      placement_seed=self.args.eval_seed + tables.GREEDY_SEED_OFFSET,
                      distance=distance)
      point[name] = 100.0 * sum(o.success for o in outcomes) / len(outcomes)
    return point

  def close(self) -> None:
    self.env.close()
