"""Memory designs: the states they give, resets, holds, files and a task only memory solves."""

import numpy as np
import pytest

from mjsoccer.learners import qtable_io
from mjsoccer.perception import memory
from mjsoccer.perception import states
from mjsoccer.rollout import loop
from mjsoccer.tasks.memory_env import MemoryVectorEnv
from mjsoccer.tasks.memory_env import with_memory
from mjsoccer.tasks.vector import TrialStart
from mjsoccer.tasks.vector import VectorStep
from mjsoccer.training import config
from mjsoccer.training import factories

SPIN_LEFT, SPIN_RIGHT, FORWARD, BACKWARD = 2, 6, 8, 0
LOST_LEFT = states.encode_g(states.BALL_LOST_LEFT, states.GOAL_LOST_LEFT)
MEDIUM_LEFT = states.encode_g(states.visible_code(states.LEFT, states.MEDIUM),
                              states.GOAL_LOST_LEFT)
LARGE_CENTRE = states.encode_g(states.visible_code(states.CENTER, states.LARGE),
                               states.GOAL_LOST_LEFT)


def _memory_after(design_name, sequence, actions=None):
  """The memory values after each S^g state of ``sequence`` (one scene)."""
  design = memory.get_design(design_name)
  history = memory.PerceptHistory(1)
  history.reset([0], [sequence[0]])
  values = [int(design.value(history)[0])]
  for step, state in enumerate(sequence[1:]):
    action = FORWARD if actions is None else actions[step]
    history.record([0], [state], [action])
    values.append(int(design.value(history)[0]))
  return values


def test_paper_design_is_the_paper_states():
  design = memory.get_design("paper")
  assert design.size == 1
  assert [memory.space_size(s) for s in ("g", "r", "c")] == [319, 11, 3770]
  assert memory.space_name("g", "paper") == "g"
  np.testing.assert_array_equal(memory.extend([5, 7], [0, 0], design), [5, 7])


def test_clock_counts_the_steps_since_the_ball_left_the_view():
  sequence = [MEDIUM_LEFT] + [LOST_LEFT] * 31 + [MEDIUM_LEFT]
  values = _memory_after("clock", sequence)
  assert values[0] == 0  # Seen.
  assert values[1:30] == [0] * 29  # Lost for 1-29 steps.
  assert values[30:32] == [1, 1]  # Lost for 30 steps and more.
  assert values[32] == 0  # Seen again.
  assert memory.space_size("g@clock") == 638 and memory.space_size("c@clock") == 7540


def test_a_ball_unseen_since_the_start_counts_as_lost_long_ago():
  assert _memory_after("clock", [LOST_LEFT, LOST_LEFT]) == [1, 1]
  assert _memory_after("clock_near", [LOST_LEFT]) == [1]


def test_clock_near_flags_a_ball_that_looked_large_recently():
  sequence = [LARGE_CENTRE] + [MEDIUM_LEFT] * 31 + [LOST_LEFT] * 2
  values = _memory_after("clock_near", sequence)
  assert values[:30] == [1] * 30  # Large now, or 1-29 steps ago.
  assert values[30:32] == [0, 0]  # Medium for 30 steps: far.
  assert values[32:] == [0, 0]  # Lost for 1-2 steps: the clock's first value.


def test_turn_is_the_last_actions_turning_sense():
  sequence = [MEDIUM_LEFT] * 4
  assert _memory_after("turn", sequence, [SPIN_LEFT, FORWARD, SPIN_RIGHT]) == [1, 0, 1, 2]


def test_reset_forgets_one_scene_only():
  design = memory.get_design("clock")
  history = memory.PerceptHistory(2)
  history.reset([0, 1], [MEDIUM_LEFT, MEDIUM_LEFT])
  for _ in range(30):
    history.record([0, 1], [LOST_LEFT, LOST_LEFT], [FORWARD, FORWARD])
  assert design.value(history).tolist() == [1, 1]
  history.reset([1], [MEDIUM_LEFT])
  assert design.value(history).tolist() == [1, 0]
  assert history.last_action.tolist() == [FORWARD, -1]


def test_space_names_and_labels():
  assert memory.split_space("c@clock")[0] == "c"
  assert memory.state_label("g@clock", LOST_LEFT * 2 + 1) == (
      "ball:lost-left goal:lost-left [ball-lost:30+]")
  with pytest.raises(ValueError, match="unknown state design 'nope'; choose one of"):
    memory.split_space("g@nope")
  with pytest.raises(ValueError, match="S\\^r takes no memory"):
    memory.space_size("r@clock")


def test_a_design_table_saves_and_loads_with_its_design(tmp_path):
  path = tmp_path / "qg.npz"
  qtable_io.save_qtable(path, np.zeros((638, 9)), space="g@clock", hyperparameters={}, seed=0)
  loaded = qtable_io.load_qtable(path, expected_space="g@clock")
  assert loaded.space == "g@clock" and loaded.values.shape == (638, 9)
  with pytest.raises(qtable_io.QTableSpaceError, match="expected 'g'"):
    qtable_io.load_qtable(path, expected_space="g")
  with pytest.raises(qtable_io.QTableShapeError, match="space 'g@clock' has shape \\(638, 9\\)"):
    qtable_io.save_qtable(path, np.zeros((319, 9)), space="g@clock", hyperparameters={}, seed=0)


class ScriptedEnv:
  """Emits a fixed S^g sequence, one state a step, whatever the actions."""

  def __init__(self, sequence):
    self.num_envs, self.task = 1, "shoot"
    self.sequence, self.t = list(sequence), 0

  def start_trials(self, ids, starts):
    self.t = 0

  def observe(self):
    return {"g": np.array([self.sequence[self.t]])}

  def step(self, actions, running):
    self.t += 1
    goal = np.array([self.t == len(self.sequence) - 1])
    return VectorStep(self.observe(), goal, np.zeros(1, bool))

  def checkpointable(self, waiting):
    return True

  def get_state(self):
    return {"t": np.array([self.t])}, {}

  def set_state(self, arrays, values):
    self.t = int(arrays["t"][0])

  def close(self):
    pass


def _decision_steps(env, max_hold_steps=100):
  steps = []
  trials = iter([TrialStart()])

  def decide(all_states, decision, ids):
    steps.append(len(steps_taken))
    return np.array([FORWARD])

  steps_taken = []
  loop.TrialRunner(env, key="g", decide=decide, next_trial=lambda index: next(trials, None),
                   on_trial_end=lambda index, outcome: None, max_hold_steps=max_hold_steps,
                   time_limit_steps=1000,
                   on_step=lambda batch: steps_taken.append(1)).run()
  return steps


def test_a_change_of_the_memory_alone_ends_a_hold():
  sequence = [MEDIUM_LEFT] + [LOST_LEFT] * 40
  assert _decision_steps(ScriptedEnv(sequence)) == [0, 1]  # The paper's: the loss only.
  assert _decision_steps(MemoryVectorEnv(ScriptedEnv(sequence), "clock")) == [0, 1, 30]


def test_the_memory_env_saves_and_restores_its_history():
  env = MemoryVectorEnv(ScriptedEnv([MEDIUM_LEFT] + [LOST_LEFT] * 40), "clock")
  env.start_trials(np.array([0]), [TrialStart()])
  for _ in range(29):
    env.step(np.array([FORWARD]), np.array([True]))
  arrays, values = env.get_state()
  after = env.step(np.array([FORWARD]), np.array([True])).states["g"]
  assert after.tolist() == [LOST_LEFT * 2 + 1]
  restored = MemoryVectorEnv(ScriptedEnv([MEDIUM_LEFT] + [LOST_LEFT] * 40), "clock")
  restored.set_state(arrays, values)
  assert restored.observe()["g"].tolist() == [LOST_LEFT * 2]
  assert restored.step(np.array([FORWARD]), np.array([True])).states["g"].tolist() == (
      after.tolist())
  assert with_memory(env.env, "paper") is env.env


class BlindPassEnv:
  """The orbit's blind leg in miniature, as S^g states.

  The ball is seen (medium, left); spinning right loses it to the left. The
  robot must then drive forward for `PASS` steps and spin left: the ball and
  the goal then line up (a goal). Spinning left sooner finds the ball where it
  started; driving on forever never finds it. In the lost state a memoryless
  table either always drives on or always spins: neither scores.
  """

  PASS = 29

  def __init__(self, num_envs):
    self.num_envs, self.task = num_envs, "shoot"
    self.lost = np.zeros(num_envs, bool)
    self.driven = np.zeros(num_envs, np.int64)

  def start_trials(self, ids, starts):
    self.lost[ids], self.driven[ids] = False, 0

  def observe(self):
    return {"g": np.where(self.lost, LOST_LEFT, MEDIUM_LEFT)}

  def step(self, actions, running):
    goal = running & self.lost & (actions == SPIN_LEFT) & (self.driven >= self.PASS)
    back = running & self.lost & (actions == SPIN_LEFT) & ~goal
    self.driven += running & self.lost & (actions == FORWARD)
    lose = running & ~self.lost & (actions == SPIN_RIGHT)
    self.lost = (self.lost | lose) & ~back & ~goal
    self.driven[back | goal] = 0
    return VectorStep(self.observe(), goal, np.zeros(self.num_envs, bool))

  def checkpointable(self, waiting):
    return True

  def get_state(self):
    return {}, {}

  def set_state(self, arrays, values):
    pass

  def close(self):
    pass


def _greedy_goals(env, q, trials=8):
  from mjsoccer.rollout import greedy
  return greedy.run_greedy(env, q, key="g", trials=trials, seed=0, max_hold_steps=30,
                           time_limit_steps=300).goals


def test_no_memoryless_table_passes_blind_and_q_learning_on_the_clock_does():
  # Every memoryless table: the lost state's action decides (the seen state
  # must spin right to get anywhere).
  for lost_action in range(9):
    table = np.zeros((states.N_STATES_G, 9))
    table[MEDIUM_LEFT, SPIN_RIGHT] = table[LOST_LEFT, lost_action] = 1.0
    assert _greedy_goals(BlindPassEnv(4), table) == 0
  # Q-learning (eqs. 4-6 with the run's devices) on the clock's states.
  args = config.TrainArgs(qg_steps=20_000)
  env = MemoryVectorEnv(BlindPassEnv(16), "clock")
  q = np.zeros((memory.space_size("g@clock"), 9))
  learner = factories.make_learner(args, "qg", q, np.random.default_rng(1), num_envs=16)
  rng = np.random.default_rng(2)
  runner = loop.TrialRunner(
      env, key="g", decide=lambda s, decision, ids: learner.choose(decision[ids], rng, envs=ids),
      next_trial=lambda index: TrialStart(), on_trial_end=lambda index, outcome: None,
      max_hold_steps=30, time_limit_steps=300, learner=learner, rewards=loop.REWARDS["shoot"])
  runner.run(budget=args.qg_steps)
  assert _greedy_goals(MemoryVectorEnv(BlindPassEnv(4), "clock"), learner.q) == 8


def test_clock_near3_tells_a_ball_lost_near_from_one_lost_far():
  near_loss = [LARGE_CENTRE, MEDIUM_LEFT] + [LOST_LEFT] * 31
  assert _memory_after("clock_near3", near_loss)[:4] == [1, 1, 1, 1]
  assert _memory_after("clock_near3", near_loss)[-1] == 2  # Lost 30+ steps: long.
  far_loss = [MEDIUM_LEFT, LOST_LEFT]
  assert _memory_after("clock_near3", far_loss) == [0, 0]
  assert memory.space_size("g@clock_near3") == 957


class RecordingEnv(ScriptedEnv):
  """`ScriptedEnv` that keeps the actions it was stepped with."""

  def __init__(self, sequence):
    super().__init__(sequence)
    self.actions = []

  def step(self, actions, running):
    self.actions.append(int(actions[0]))
    return super().step(actions, running)


def test_the_bit_design_steps_the_motor_part_and_remembers_the_bit_the_action_set():
  inner = RecordingEnv([MEDIUM_LEFT] * 5)
  env = MemoryVectorEnv(inner, "bit")
  env.start_trials(np.array([0]), [TrialStart()])
  assert env.observe()["g"].tolist() == [MEDIUM_LEFT * 2]  # No bit set yet.
  after = env.step(np.array([FORWARD + 9]), np.array([True]))  # Forward, set the bit.
  assert inner.actions == [FORWARD] and after.states["g"].tolist() == [MEDIUM_LEFT * 2 + 1]
  assert env.step(np.array([SPIN_LEFT]), np.array([True])).states["g"].tolist() == [
      MEDIUM_LEFT * 2]  # Spin left, clear the bit.
  env.step(np.array([FORWARD + 9]), np.array([True]))
  env.start_trials(np.array([0]), [TrialStart()])
  assert env.observe()["g"].tolist() == [MEDIUM_LEFT * 2]  # A new trial clears it.
  with pytest.raises(ValueError, match="takes actions 0..17"):
    env.step(np.array([18]), np.array([True]))


def test_a_bit_table_has_eighteen_actions_and_stays_out_of_runs_and_robots(tmp_path):
  path = tmp_path / "qg.npz"
  qtable_io.save_qtable(path, np.zeros((638, 18)), space="g@bit", hyperparameters={}, seed=0)
  assert qtable_io.load_qtable(path, expected_space="g@bit").values.shape == (638, 18)
  with pytest.raises(qtable_io.QTableShapeError, match="has shape \\(638, 18\\)"):
    qtable_io.save_qtable(path, np.zeros((638, 9)), space="g@bit", hyperparameters={}, seed=0)
  assert factories._initial_table(config.TrainArgs(), "qg@bit", 0).shape == (638, 18)
  with pytest.raises(ValueError, match="design 'bit' sets its memory by the action"):
    config.TrainArgs(states=("paper", "bit"))
  from mjsoccer.realrobot import policy
  with pytest.raises(policy.PolicyMismatchError, match="not a robot policy"):
    policy.load_policy(policy=path)


def test_no_table_on_the_bit_times_the_blind_pass():
  # The bit changes only when a decision sets it, and every change ends the
  # hold after a step: a pass held to the cap meets the same state again.
  moves = [motor + 9 * bit for motor in (FORWARD, SPIN_LEFT, SPIN_RIGHT) for bit in (0, 1)]
  for seen_bit in (0, 1):
    for lost0 in moves:
      for lost1 in moves:
        table = np.zeros((memory.space_size("g@bit"), 18))
        table[MEDIUM_LEFT * 2:MEDIUM_LEFT * 2 + 2, SPIN_RIGHT + 9 * seen_bit] = 1.0
        table[LOST_LEFT * 2, lost0] = table[LOST_LEFT * 2 + 1, lost1] = 1.0
        assert _greedy_goals(MemoryVectorEnv(BlindPassEnv(2), "bit"), table, trials=2) == 0
