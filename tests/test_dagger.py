"""DAgger (`mjsoccer.deeprl.dagger`): a student that sees less than its teacher."""

import dataclasses

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import torch  # noqa: E402
from gymnasium import spaces  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.vec_env.base_vec_env import VecEnv  # noqa: E402

from mjsoccer import files  # noqa: E402
from mjsoccer.deeprl import asymmetric  # noqa: E402
from mjsoccer.deeprl import dagger  # noqa: E402
from mjsoccer.deeprl.config import DeepArgs  # noqa: E402

# The chain: from the start (0) action 0 leads to state 1, action 1 to state 2.
# From 1 action 1 scores, from 2 action 0 scores; the other action, or any
# action at the start once more, goes back to the start. The student's sensor
# shows 1 and 2 alike: it sees (start, either branch).
SENSOR = np.array([0, 1, 1])
TEACHER = np.array([0, 1, 0])  # The teacher's action in each true state.
N_SENSED, N_TRUE = 2, 3


class ChainVecEnv(VecEnv):
  """Trials of the chain, each ended by a score or after 6 steps. An
  observation is the sensor's one-hot reading, then the true state's."""

  def __init__(self, num_envs: int):
    space = spaces.Box(0.0, 1.0, (N_SENSED + N_TRUE,), np.float32)
    super().__init__(num_envs, space, spaces.Discrete(2))
    self.state = np.zeros(num_envs, np.int64)
    self.steps = np.zeros(num_envs, np.int64)
    self.scores = self.trials = 0

  def _obs(self):
    obs = np.zeros((self.num_envs, N_SENSED + N_TRUE), np.float32)
    obs[np.arange(self.num_envs), SENSOR[self.state]] = 1.0
    obs[np.arange(self.num_envs), N_SENSED + self.state] = 1.0
    return obs

  def reset(self):
    self.state[:] = 0
    self.steps[:] = 0
    return self._obs()

  def step_async(self, actions):
    self._actions = np.asarray(actions)

  def step_wait(self):
    a, s = self._actions, self.state
    scored = ((s == 1) & (a == 1)) | ((s == 2) & (a == 0))
    self.state = np.where(s == 0, 1 + a, 0)
    self.steps += 1
    dones = scored | (self.steps >= 6)
    self.scores += int(scored.sum())
    self.trials += int(dones.sum())
    self.state[dones] = 0
    self.steps[dones] = 0
    infos = [{"control_steps": 1} for _ in range(self.num_envs)]
    return self._obs(), scored.astype(np.float32), dones, infos

  def seed(self, seed=None):
    return [seed] * self.num_envs

  def close(self):
    pass

  def get_attr(self, name, indices=None):
    return [None] * self.num_envs

  def set_attr(self, name, value, indices=None):
    pass

  def env_method(self, name, *args, indices=None, **kwargs):
    return [None] * self.num_envs

  def env_is_wrapped(self, wrapper_class, indices=None):
    return [False] * self.num_envs


class ChainTeacher:
  """Reads the true state (the columns after the sensor's) and acts as TEACHER."""

  class policy:
    @staticmethod
    def get_distribution(obs):
      state = obs.argmax(dim=1)
      probs = torch.full((obs.shape[0], 2), 0.01)
      probs[torch.arange(obs.shape[0]), torch.as_tensor(TEACHER)[state]] = 0.99

      class Wrapped:
        distribution = torch.distributions.Categorical(probs=probs)
      return Wrapped


def _student(env):
  return PPO(asymmetric.AsymmetricMlpPolicy, env, seed=0, device="cpu", n_steps=8,
             batch_size=64, policy_kwargs=dict(actor_inputs=N_SENSED, net_arch=dict(pi=[], vf=[8])))


def _greedy_success(model, trials: int = 64) -> float:
  env = ChainVecEnv(trials)
  obs = env.reset()
  done = np.zeros(trials, bool)
  scored = np.zeros(trials, bool)
  for _ in range(6):
    blind = asymmetric.student_observations(obs[:, :N_SENSED], N_TRUE)
    actions, _ = model.predict(blind, deterministic=True)
    obs, reward, dones, _ = env.step(actions)
    scored |= (reward > 0) & ~done
    done |= dones
  return float(scored.mean())


def test_the_student_learns_the_best_policy_its_sensor_allows(monkeypatch):
  """Imitated on the teacher's own trials only, the sensor's 'either branch'
  would be labelled by state 1 alone; DAgger's student, labelled on the states
  it visits itself (the wrong branch too while it is still learning), ends on
  the one policy its sensor can hold that always scores: the teacher's branch,
  then that branch's action."""
  env = ChainVecEnv(16)
  model = _student(env)
  assert _greedy_success(model) < 1.0
  monkeypatch.setattr(dagger, "teacher_model", lambda args, seed: ChainTeacher)
  args = DeepArgs(observation="features", critic="privileged", teacher="chain",
                  dagger_steps=4000, dagger_rounds=5, steps=4000)
  summary = dagger.train(args, model, env, seed=0, own_columns=N_SENSED,
                         privileged_columns=N_TRUE)
  assert summary["control_steps"] == 4000
  assert [r["beta"] for r in summary["rounds"]] == [1.0, 0.75, 0.5, 0.25, 0.0]
  assert [r["control_steps"] for r in summary["rounds"]] == [800, 1600, 2400, 3200, 4000]
  assert _greedy_success(model) == 1.0
  with torch.no_grad():
    sensed = torch.eye(N_SENSED + N_TRUE)[:N_SENSED]
    chosen = model.policy.get_distribution(sensed).distribution.probs.argmax(dim=1)
  assert chosen.tolist() == [0, 1]  # The start: branch 1; either branch: state 1's action.


def test_a_student_needs_a_finished_teacher_on_the_true_poses(tmp_path):
  with pytest.raises(ValueError, match="add --critic privileged"):
    DeepArgs(observation="features", teacher="runs/t", dagger_steps=10)
  with pytest.raises(ValueError, match="go together"):
    DeepArgs(observation="features", critic="privileged", teacher="runs/t")
  args = DeepArgs(observation="features", critic="privileged", teacher=str(tmp_path),
                  dagger_steps=10)
  with pytest.raises(ValueError, match="not a deep-RL run folder"):
    dagger.teacher_model(args, 0)
  files.write_json_atomic(tmp_path / "args.json", DeepArgs(observation="features").to_json())
  with pytest.raises(ValueError, match="a teacher is ppo on privileged"):
    dagger.teacher_model(args, 0)


TINY = dict(seeds=(0,), num_envs=8, checkpoint_steps=1024, test_trials=2, time_limit_steps=60,
            train_time_limit_steps=60, n_bootstrap=50, greedy_trials=2, curriculum=False)


@pytest.fixture(scope="module")
def tiny_teacher(tmp_path_factory):
  """A teacher run: PPO on the true poses, shaped, its actions repeated."""
  from mjsoccer.deeprl import __main__ as deeprl_main
  teacher = DeepArgs(out=str(tmp_path_factory.mktemp("teacher")), observation="privileged",
                     steps=2048, shaping="ball_and_robot", action_repeat=2, **TINY)
  deeprl_main.run(teacher)
  return teacher


@pytest.mark.slow
def test_a_student_of_a_teacher_trains_resumes_and_is_tested_on_its_camera(tmp_path,
                                                                           tiny_teacher):
  """The teacher (PPO on the true poses, shaped and with repeated actions)
  teaches a camera-features student by DAgger, then RL with the privileged
  critic; interrupted after its DAgger chunk, the student resumes to the same
  agent, and its test reads no true pose."""
  from mjsoccer.deeprl import __main__ as deeprl_main
  from mjsoccer.deeprl import agents
  from mjsoccer.deeprl import learn
  teacher = tiny_teacher
  student = DeepArgs(algo="recurrent_ppo", observation="features", critic="privileged",
                     teacher=teacher.out, dagger_steps=1024, dagger_rounds=2, steps=3072,
                     action_repeat=2, **TINY)
  learn.train_seed(student, tmp_path / "whole", 0)
  learn.train_seed(student, tmp_path / "resumed", 0, max_chunks=1)
  progress = files.read_json(learn.seed_dir(tmp_path / "resumed", 0) / "progress.json")
  assert progress["dagger"]["control_steps"] == 1024 and len(progress["dagger"]["rounds"]) == 2
  assert not (learn.seed_dir(tmp_path / "resumed", 0) / "done.json").exists()
  learn.train_seed(student, tmp_path / "resumed", 0)
  whole, resumed = (agents.load_model(student, learn.model_path(tmp_path / name, 0), None)
                    .policy.state_dict() for name in ("whole", "resumed"))
  assert all(torch.equal(whole[key], resumed[key]) for key in whole)
  curve = files.read_json(learn.seed_dir(tmp_path / "whole", 0) / "progress.json")["curve"]
  assert curve[0]["phase"] == "dagger" and curve[-1]["control_steps"] >= 3072
  path = deeprl_main.run(dataclasses.replace(student, out=str(tmp_path / "whole")))
  row = student.row
  assert row.endswith("_privileged-critic_dagger")
  assert files.read_json(path)["methods"][row]["n_trials"] == 2
  from mjsoccer.studies import student_gap
  gap = student_gap.measure(teacher.out, str(tmp_path / "whole"), seed=0, trials=2)
  student_rate = files.read_json(path)["methods"][row]["shoot_rate"]["mean"]
  assert gap["student_drives"]["shoot_rate"] == pytest.approx(student_rate)  # The same trials.
  for driver in ("teacher_drives", "student_drives"):
    assert 0.0 <= gap[driver]["agreement"] <= 1.0 and gap[driver]["kl_teacher_student"] >= 0.0
  from mjsoccer.studies import rendered_check
  seen = rendered_check.check(str(tmp_path / "whole"), seed=0, trials=2)
  assert seen["projected"]["shoot_rate"] == pytest.approx(student_rate)
  assert len(seen["outcomes"]) == 2 and seen["trials"] == 2
