"""The Q-table student (`mjsoccer.deeprl.table_student`): a deep student counted in a design's states."""

import gymnasium
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO  # noqa: E402

from mjsoccer.adapters.config import AdapterConfig  # noqa: E402
from mjsoccer.adapters.gym_vector import single_observation_space  # noqa: E402
from mjsoccer.deeprl import table_student  # noqa: E402
from mjsoccer.deeprl.config import DeepArgs  # noqa: E402
from mjsoccer.perception import memory  # noqa: E402
from mjsoccer.perception import states  # noqa: E402

ARGS = DeepArgs(observation="features", action_repeat=4, train_time_limit_steps=40)
STUDENT_ACTION = 4


class _Spaces(gymnasium.Env):
  observation_space = single_observation_space(AdapterConfig(observation="features"))
  action_space = gymnasium.spaces.Discrete(9)


def _student_of_one_action(action: int):
  """A feedforward camera student whose most probable action is always ``action``."""
  model = PPO("MlpPolicy", _Spaces(), seed=0, device="cpu")
  model.policy.action_net.bias.data[:] = 0.0
  model.policy.action_net.weight.data[:] = 0.0
  model.policy.action_net.bias.data[action] = 10.0
  return model


def test_a_table_driving_is_labelled_by_the_student_at_every_step():
  model = _student_of_one_action(STUDENT_ACTION)
  size = memory.space_size(memory.space_name("g", "clock_near"))
  table = np.zeros(size, np.int64)  # The table drives with action 0 everywhere.
  counts, figures = table_student.count_actions(ARGS, model, "clock_near", trials=6, seed=0,
                                                round_index=1, table=table)
  assert counts.shape == (2 * states.N_STATES_G, 9) == (size, 9)
  assert figures["driver"] == "table" and figures["trials"] == 6
  assert counts.sum() == figures["steps"] > 0  # Every step of every trial counts ...
  assert counts[:, STUDENT_ACTION].sum() == counts.sum()  # ... with the student's action.


def test_the_student_driving_counts_only_its_won_trials_and_the_table_takes_their_actions():
  model = _student_of_one_action(STUDENT_ACTION)
  q, rounds = table_student.fit_table(ARGS, model, "clock_near", seed=0, fit_trials=6,
                                      dagger_rounds=1, dagger_trials=4)
  cloned, dagger = rounds
  assert cloned["driver"] == "student" and dagger["driver"] == "table"
  if cloned["goals"] == 0:  # A student that never scores teaches the cloning nothing.
    assert cloned["states_counted"] == 0
  assert dagger["states_counted"] > 0
  counted = q[:, STUDENT_ACTION] == 1.0
  assert q.shape[1] == 9 and np.all(q.sum(axis=1) == 1.0)
  assert counted.sum() >= dagger["states_counted"]


def test_a_table_is_read_from_a_camera_student_or_a_teacher_on_the_true_poses():
  with pytest.raises(ValueError, match="camera's features or the true poses"):
    table_student.fit_config(DeepArgs(observation="state"), 4)
  assert table_student.fit_config(DeepArgs(observation="privileged"), 4).observation == (
      "privileged")


def test_a_table_students_q_is_tested_as_the_run_tests_only_qg_and_loads_for_the_robot(tmp_path):
  from mjsoccer.realrobot import policy as policy_lib
  from mjsoccer.studies import table_student as study
  size = memory.space_size(memory.space_name("g", "clock_near"))
  q = np.eye(9)[np.random.default_rng(0).integers(0, 9, size)]
  found = study.test_table(tmp_path, q, "clock_near", seed=3, trials=2, extra=dict(round=0),
                           max_hold_steps=12)
  assert found["trials"] == 2 and 0 <= found["goals"] <= 2
  loaded = policy_lib.load_policy(run_dir=tmp_path, method="only_qg@clock_near", seed=3)
  assert loaded.method == "only_qg@clock_near" and loaded.design == "clock_near"
  assert loaded.max_hold_steps == 12
