"""`test_seed`: a trained agent on Table 1's common trials, deterministically.

The tests are `mjsoccer.train`'s: trial i placed by ``[eval_seed, i]`` in
shoot_avoid against the paper's enemy, from random starts ("main") and from
easy missions ("easy"), on the batched simulator, each trial up to
``time_limit_steps``. An agent trained in shoot sees shoot's view (its
state space, and features without the enemy), as only_qg does. Actions are
the policy's most probable (``deterministic=True``); a recurrent policy's
memory starts empty at each trial.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjsoccer.adapters.config import AdapterConfig
from mjsoccer.adapters.gym_vector import make_inner_env
from mjsoccer.adapters.gym_vector import observe
from mjsoccer.deeprl import agents
from mjsoccer.deeprl import learn
from mjsoccer.deeprl.config import DeepArgs
from mjsoccer.rollout import greedy
from mjsoccer.training import evaluation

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


def test_seed(args: DeepArgs, out, seed: int, distance: float | None) -> list[dict]:
  """Seed ``seed``'s agent on the common trials: one outcome dict per trial."""
  import torch
  torch.set_num_threads(args.torch_threads)
  model = agents.load_model(args, learn.model_path(out, seed), env=None)
  config = test_config(args, args.test_trials)
  env = make_inner_env(config, seed=[args.eval_seed, seed, evaluation.TIE_SALT])
  recurrent = args.algo == "recurrent_ppo"
  memory_state = None
  if recurrent:
    layers, size = model.policy.lstm_actor.num_layers, model.policy.lstm_actor.hidden_size
    memory_state = (np.zeros((layers, env.num_envs, size), np.float32),
                    np.zeros((layers, env.num_envs, size), np.float32))
  fresh = np.ones(env.num_envs, bool)

  def on_start(index, trial):
    fresh[index] = True

  def decide(all_states, decision, ids):
    observations = observe(config, env)[ids]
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

  outcomes = greedy.run_common_trials(
      env, key=config.key, decide=decide, trials=args.test_trials,
      seed=args.eval_seed, max_hold_steps=args.max_hold_steps if args.hold else 1,
      time_limit_steps=args.time_limit_steps, mission_distance=distance, on_start=on_start)
  env.close()
  return [dataclasses.asdict(o) for o in outcomes]
