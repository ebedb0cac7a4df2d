"""Training with privileged information in simulation: shaping on the true poses,
and asymmetric actor-critics whose critic reads them while the actor does not."""

import dataclasses
import math

import gymnasium
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import torch  # noqa: E402

from mjsoccer.adapters.gym_vector import SoccerVectorEnv  # noqa: E402
from mjsoccer.adapters.gym_vector import actor_inputs  # noqa: E402
from mjsoccer.deeprl import agents  # noqa: E402
from mjsoccer.deeprl import asymmetric  # noqa: E402
from mjsoccer.deeprl.config import DeepArgs  # noqa: E402
from mjsoccer.perception import features as feature_lib  # noqa: E402
from mjsoccer.tasks import privileged  # noqa: E402

N_TRUE = len(privileged.FIELDS)


def _poses(robot, ball):
  return {"robot": np.array([robot], float), "ball": np.array([ball], float)}


def test_the_shaping_potentials_read_the_ball_the_robot_and_the_alignment():
  # The ball 0.5 m below the goal's centre, the robot 0.3 m behind it on its line.
  behind = _poses((0.0, 0.2, math.pi / 2), (0.0, 0.5, 0.0))
  assert privileged.potentials(behind, "none")[0] == 0.0
  assert privileged.potentials(behind, "ball")[0] == pytest.approx(-0.5)
  assert privileged.potentials(behind, "ball_and_robot")[0] == pytest.approx(-0.5 - 0.5 * 0.3)
  assert privileged.potentials(behind, "behind_ball")[0] == pytest.approx(-0.65 + 0.5)
  in_front = _poses((0.0, 0.8, -math.pi / 2), (0.0, 0.5, 0.0))
  assert privileged.potentials(in_front, "behind_ball")[0] == pytest.approx(-0.65 - 0.5)
  with pytest.raises(ValueError, match="unknown shaping 'nope'"):
    privileged.potentials(behind, "nope")


def test_a_shaped_decision_earns_gamma_times_the_next_potential_less_this_one():
  """Ng et al.'s shaping: each decision earns ``gamma * phi(after) - phi(before)``
  beside the goal's reward, ``-phi(before)`` where it scores (the trial's end has
  potential 0), so that the best policy is the unshaped one's."""
  gamma = 0.9
  plain = SoccerVectorEnv("shoot", 6, observation="features", time_limit_steps=60,
                          mission_distance=0.3)
  shaped = SoccerVectorEnv("shoot", 6, observation="features", time_limit_steps=60,
                           mission_distance=0.3, shaping="behind_ball", shaping_gamma=gamma)
  plain.reset(seed=3)
  shaped.reset(seed=3)
  rng = np.random.default_rng(0)
  goals = 0
  for _ in range(60):
    actions = np.where(rng.random(6) < 0.6, 8, rng.integers(0, 9, 6))  # Mostly ahead.
    _, base, *_ = plain.step(actions)
    before = privileged.potentials(shaped._env.physics.poses(), "behind_ball")
    inner = shaped._env
    _, reward, terminated, truncated, info = shaped.step(actions)
    after = privileged.potentials(inner.physics.poses(), "behind_ball")
    # An ended trial's next one is placed after the step: its potential is the new start's.
    ended = terminated | truncated
    expected = np.where(terminated, -before, gamma * after - before)
    np.testing.assert_allclose((reward - base)[~ended], expected[~ended], atol=1e-5)
    np.testing.assert_allclose((reward - base)[terminated], expected[terminated], atol=1e-5)
    goals += int(terminated.sum())
  assert goals > 0


def test_shaping_and_appended_poses_are_refused_where_they_cannot_be_read():
  with pytest.raises(ValueError, match="take shaping 'none'"):
    SoccerVectorEnv("shoot", 2, observation="pixels", shaping="ball")
  with pytest.raises(ValueError, match="take onehot or features"):
    SoccerVectorEnv("shoot", 2, observation="state", with_privileged=True)
  with pytest.raises(ValueError, match="algo ppo or recurrent_ppo"):
    DeepArgs(algo="dqn", observation="features", critic="privileged")


def test_the_appended_poses_follow_the_actors_own_observation():
  env = SoccerVectorEnv("shoot_avoid", 3, observation="features", with_privileged=True,
                        view="shoot")
  first, _ = env.reset(seed=1)
  own = len(feature_lib.VECTOR_FIELDS)
  assert actor_inputs(env.config) == own and first.shape == (3, own + N_TRUE)
  assert env.observation_space.contains(first)
  truth = privileged.privileged_observations(env._env.physics.poses())
  enemy = [i for i, f in enumerate(privileged.FIELDS) if f.startswith("enemy_")]
  truth[:, enemy] = 0.0  # Shoot's view: no enemy, in the critic's columns too.
  np.testing.assert_allclose(first[:, own:], truth)


def _model(algo: str, observation: str = "features"):
  args = DeepArgs(algo=algo, observation=observation, critic="privileged", num_envs=4)
  from mjsoccer.adapters.sb3_vec import SoccerSB3VecEnv
  venv = SoccerSB3VecEnv("shoot", 4, observation=observation, with_privileged=True)
  return args, agents.make_model(args, venv, seed=0), venv


def _observation_gradients(policy, obs: torch.Tensor, recurrent: bool):
  obs = obs.clone().requires_grad_(True)
  if recurrent:
    states = torch.zeros(policy.lstm_hidden_state_shape[0], obs.shape[0],
                         policy.lstm_hidden_state_shape[2])
    starts = torch.ones(obs.shape[0])
    distribution, _ = policy.get_distribution(obs, (states, states), starts)
    value = policy.predict_values(obs, (states, states), starts)
  else:
    distribution = policy.get_distribution(obs)
    value = policy.predict_values(obs)
  actor, = torch.autograd.grad(distribution.distribution.logits.sum(), obs, retain_graph=True)
  critic, = torch.autograd.grad(value.sum(), obs)
  return actor, critic


@pytest.mark.parametrize("algo", ["ppo", "recurrent_ppo"])
def test_the_critic_reads_the_true_poses_and_the_actor_does_not(algo):
  args, model, venv = _model(algo)
  own = len(feature_lib.VECTOR_FIELDS)
  policy = model.policy
  if algo == "ppo":
    assert policy.mlp_extractor.policy_net[0].in_features == own
    assert policy.mlp_extractor.value_net[0].in_features == own + N_TRUE
  else:
    assert policy.lstm_actor.input_size == own
    assert policy.lstm_critic.input_size == own + N_TRUE
  obs = torch.as_tensor(venv.reset())
  actor, critic = _observation_gradients(policy, obs, recurrent=algo == "recurrent_ppo")
  assert torch.all(actor[:, own:] == 0) and torch.any(actor[:, :own] != 0)
  assert torch.any(critic[:, own:] != 0)
  venv.close()


@pytest.mark.parametrize("algo", ["ppo", "recurrent_ppo"])
def test_a_student_acts_the_same_without_the_true_poses(algo, tmp_path):
  """At test time the robot has no true poses (NaN where they were): the
  actor's actions are those it takes beside them, and they survive a save."""
  args, model, venv = _model(algo)
  obs = venv.reset()
  own = len(feature_lib.VECTOR_FIELDS)
  blind = asymmetric.student_observations(obs[:, :own], N_TRUE)
  assert np.isnan(blind[:, own:]).all()
  seen, _ = model.predict(obs, deterministic=True)
  acted, _ = model.predict(blind, deterministic=True)
  np.testing.assert_array_equal(seen, acted)
  model.save(tmp_path / "student.zip")
  loaded = agents.load_model(args, tmp_path / "student.zip", env=None)
  np.testing.assert_array_equal(loaded.predict(blind, deterministic=True)[0], acted)
  assert loaded.policy.actor_inputs == own
  venv.close()


def test_a_tabular_actor_is_a_table_of_preferences_per_state():
  """On one-hot states with no hidden layer for the actor, its logits for a
  state are one row of a table (and the bias)."""
  from mjsoccer.adapters.sb3_vec import SoccerSB3VecEnv
  venv = SoccerSB3VecEnv("shoot", 2, observation="onehot", with_privileged=True)
  from stable_baselines3 import PPO
  n_states = actor_inputs(venv.env.config)
  model = PPO(asymmetric.AsymmetricMlpPolicy, venv, seed=0, device="cpu", n_steps=8,
              batch_size=16, policy_kwargs=dict(actor_inputs=n_states, net_arch=dict(pi=[], vf=[16])))
  obs = torch.as_tensor(venv.reset())
  logits = model.policy.get_distribution(obs).distribution.logits
  state = obs[:, :n_states].argmax(dim=1)
  table = model.policy.action_net.weight.T + model.policy.action_net.bias
  torch.testing.assert_close(logits, torch.log_softmax(table[state], dim=1))
  venv.close()


def test_a_repeated_action_lasts_its_count_in_training_and_in_the_tests():
  env = SoccerVectorEnv("shoot", 3, observation="privileged", action_repeat=4)
  env.reset(seed=1)
  _, _, terminated, truncated, info = env.step(np.full(3, 8))
  assert (info["control_steps"][~(terminated | truncated)] == 4).all()
  with pytest.raises(ValueError, match="take one or the other"):
    SoccerVectorEnv("shoot", 2, hold=True, action_repeat=2)
  from mjsoccer.deeprl import evaluate
  repeats = evaluate.Repeats(2, 3)
  chosen = iter([np.array([5, 6]), np.array([7, 1]), np.array([2])])
  seen = [repeats.actions(np.arange(2), lambda ids: next(chosen)).tolist() for _ in range(4)]
  assert seen == [[5, 6], [5, 6], [5, 6], [7, 1]]
  repeats.restart(1)  # A new trial in simulation 1 chooses at once.
  assert repeats.actions(np.arange(2), lambda ids: next(chosen)).tolist() == [7, 2]


def test_rendered_features_are_what_projection_computes_from_the_poses():
  """The rendered camera's features (dm_control, segmented images) agree with
  the batched simulator's projected ones on the same placements."""
  projected = SoccerVectorEnv("shoot", 2, observation="features")
  rendered = SoccerVectorEnv("shoot", 2, observation="features", rendered=True)
  a, _ = projected.reset(seed=4)
  b, _ = rendered.reset(seed=4)
  for _ in range(4):
    a = projected.step(np.full(2, 3))[0]
    b = rendered.step(np.full(2, 3))[0]
  visible = [i for i, f in enumerate(feature_lib.VECTOR_FIELDS) if f.endswith("visible")]
  np.testing.assert_array_equal(a[:, visible], b[:, visible])
  np.testing.assert_allclose(a, b, atol=0.05)
  with pytest.raises(ValueError, match="take shaping 'none' and with_privileged false"):
    SoccerVectorEnv("shoot", 2, observation="features", rendered=True, shaping="ball")
  projected.close()
  rendered.close()


def test_the_table_actor_option_builds_a_table_over_the_students_states():
  args = DeepArgs(observation="onehot", design="clock_near", hold=True, critic="privileged",
                  table_actor=True, hidden=(32,))
  kwargs = agents.hyperparameters(args)["policy_kwargs"]
  assert kwargs["net_arch"] == dict(pi=[], vf=[32]) and kwargs["actor_inputs"] == agents.actor_inputs(args)
  assert args.row.endswith("_table@clock_near")
  with pytest.raises(ValueError, match="table_actor is a table over one-hot states"):
    DeepArgs(observation="features", table_actor=True)


def test_ppos_epochs_and_minibatch_are_options_of_the_run():
  from stable_baselines3 import PPO
  args = DeepArgs(observation="privileged", n_epochs=10, batch_size=256, learning_rate=1e-3)
  found = agents.hyperparameters(args)
  assert (found["n_epochs"], found["batch_size"], found["learning_rate"]) == (10, 256, 1e-3)
  model = PPO("MlpPolicy", _Box(), device="cpu", **found)
  assert (model.n_epochs, model.batch_size) == (10, 256)
  assert model.policy.optimizer.param_groups[0]["lr"] == 1e-3
  assert agents.hyperparameters(DeepArgs())["n_epochs"] == agents.HYPERPARAMETERS["ppo"]["n_epochs"]
  with pytest.raises(ValueError, match="n_epochs=10 is PPO's"):
    DeepArgs(algo="dqn", n_epochs=10)
  with pytest.raises(ValueError, match="learning_rate=0.0 must be > 0"):
    DeepArgs(learning_rate=0.0)
  with pytest.raises(ValueError, match="batch_size=0 is PPO's"):
    DeepArgs(batch_size=0)


class _Box(gymnasium.Env):
  observation_space = gymnasium.spaces.Box(-1.0, 1.0, (3,))
  action_space = gymnasium.spaces.Discrete(9)


def test_a_table_actor_starts_from_a_tables_greedy_actions(tmp_path):
  from mjsoccer.deeprl import evaluate
  from mjsoccer.learners import qtable_io
  from mjsoccer.perception import memory
  space = memory.space_name("g", "clock_near")
  n_states = memory.space_size(space)
  actions = np.random.default_rng(3).integers(0, 9, n_states)
  path = tmp_path / "qg@clock_near.npz"
  qtable_io.save_qtable(path, np.eye(9)[actions], space=space, hyperparameters={}, seed=0)
  args = DeepArgs(observation="onehot", design="clock_near", hold=True, critic="privileged",
                  table_actor=True, table_start=str(path), hidden=(16,))
  from mjsoccer.deeprl import learn
  env = learn.make_train_env(dataclasses.replace(args, num_envs=2))
  model = agents.make_model(args, env, 0)
  observations = np.concatenate([np.eye(n_states, dtype=np.float32),
                                 np.full((n_states, N_TRUE), np.nan, np.float32)], axis=1)
  probabilities, _ = evaluate.action_probabilities(model.policy, observations)
  np.testing.assert_array_equal(probabilities.argmax(axis=1), actions)
  np.testing.assert_allclose(probabilities.max(axis=1), agents.TABLE_START_PROBABILITY, rtol=1e-5)
  assert args.row.endswith("_table-started@clock_near")
  env.close()
  with pytest.raises(ValueError, match="add --table-actor true"):
    DeepArgs(observation="onehot", table_start=str(path))
  paper = DeepArgs(observation="onehot", critic="privileged", table_actor=True,
                   table_start=str(path))
  with pytest.raises(ValueError, match="table_start: "):
    agents.table_start_actions(paper)
