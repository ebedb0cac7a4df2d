"""The learning enemy: its camera's view, the table modes of the batched
simulator, and self-play end to end."""

import json
import math

import numpy as np
import pytest

from mjsoccer import paper
from mjsoccer import run_folder
from mjsoccer.learners import qtable_io
from mjsoccer.perception import states
from mjsoccer.tasks import batched_env
from mjsoccer.tasks import enemy as enemy_lib
from mjsoccer.tasks import vector
from mjsoccer.training import config
from mjsoccer.training import factories
from mjsoccer.training import jobs
from mjsoccer.training import selfplay
from mjsoccer.training import tables

N_C = states.N_STATES_C


def _table(action):
  table = np.zeros((N_C, paper.NUM_ACTIONS))
  table[:, action] = 1.0
  return table


def _start(env, distance=None):
  env.start_trials(np.arange(env.num_envs),
                   [vector.TrialStart(seed=[5, i], mission_distance=distance)
                    for i in range(env.num_envs)])


def test_the_enemy_sees_the_robot_through_its_own_camera():
  env = batched_env.BatchedVectorEnv("shoot_avoid", 64, seed=0, enemy_mode="learned",
                                     enemy_table=_table(paper.STOP_ACTION))
  _start(env)
  scenes = env.physics.scenes()
  angle = np.degrees(np.abs(enemy_lib.bearings(scenes.enemy, scenes.robot[:, :2])))
  robot_code = np.array([states.decode_c(int(c))[2] for c in env.enemy_view()])
  ahead, behind = angle < 8, angle > 30
  assert ahead.sum() >= 2 and behind.sum() >= 10
  assert (robot_code[ahead] < states.ENEMY_LOST_LEFT).all()  # Seen.
  assert (robot_code[behind] >= states.ENEMY_LOST_LEFT).all()  # Lost to one side.


@pytest.mark.parametrize("action, moves", [(paper.FORWARD_ACTION, True),
                                           (paper.STOP_ACTION, False)])
def test_a_learned_enemy_acts_by_its_table(action, moves):
  env = batched_env.BatchedVectorEnv("shoot_avoid", 8, seed=1, enemy_mode="learned",
                                     enemy_table=_table(action))
  _start(env)
  before = env.physics.poses()["enemy"].copy()
  for _ in range(30):
    env.step(np.full(8, paper.STOP_ACTION), np.ones(8, bool))
  after = env.physics.poses()["enemy"]
  travelled = np.hypot(*(after[:, :2] - before[:, :2]).T)
  heading = np.stack([np.cos(before[:, 2]), np.sin(before[:, 2])], axis=1)
  forward = ((after[:, :2] - before[:, :2]) * heading).sum(axis=1)
  if moves:
    free = travelled > 0.05  # Not blocked by a wall or the robot.
    assert free.sum() >= 4 and (forward[free] > 0).all()
  else:
    assert travelled.max() < 0.01


def test_in_learner_mode_the_actions_are_the_enemys_and_the_robot_plays_its_table():
  env = batched_env.BatchedVectorEnv("shoot_avoid", 8, seed=2, enemy_mode="learner",
                                     robot_table=_table(paper.STOP_ACTION))
  _start(env)
  observed = env.observe()
  assert set(observed) == {"c"}
  np.testing.assert_array_equal(observed["c"], env.enemy_view())
  robot = env.physics.poses()["robot"].copy()
  enemy = env.physics.poses()["enemy"].copy()
  for _ in range(30):
    env.step(np.full(8, paper.FORWARD_ACTION), np.ones(8, bool))
  assert np.hypot(*(env.physics.poses()["robot"][:, :2] - robot[:, :2]).T).max() < 0.05
  assert np.hypot(*(env.physics.poses()["enemy"][:, :2] - enemy[:, :2]).T).max() > 0.1


def test_table_modes_restore_a_checkpoint_and_continue_exactly():
  table = np.random.default_rng(3).random((N_C, paper.NUM_ACTIONS))
  envs = [batched_env.BatchedVectorEnv("shoot_avoid", 6, seed=4, enemy_mode="learned",
                                       enemy_table=table) for _ in range(2)]
  _start(envs[0], distance=0.4)
  rng = np.random.default_rng(0)
  for _ in range(20):
    envs[0].step(rng.integers(9, size=6), np.ones(6, bool))
  arrays, values = envs[0].get_state()
  envs[1].set_state(arrays, values)
  moves = rng.integers(9, size=(40, 6))
  for env in envs:
    views = []
    for move in moves:
      env.step(move, np.ones(6, bool))
      views.append(env.enemy_view())
    env.views = np.array(views)
  np.testing.assert_array_equal(envs[0].views, envs[1].views)
  np.testing.assert_array_equal(envs[0].physics.poses()["enemy"], envs[1].physics.poses()["enemy"])


@pytest.mark.parametrize("kwargs, message", [
    (dict(task="avoid", enemy_mode="learned", enemy_table=_table(0)), "plays shoot_avoid"),
    (dict(task="shoot_avoid", enemy_mode="learned"), "needs enemy_table"),
    (dict(task="shoot_avoid", enemy_mode="learned", enemy_table=np.zeros((319, 9))),
     r"shape \(319, 9\)"),
    (dict(task="shoot_avoid", enemy_mode="paper", robot_table=_table(0)), "is for enemy_mode"),
    (dict(task="shoot_avoid", enemy_mode="clever"), "unknown enemy_mode"),
])
def test_table_modes_refuse_what_they_cannot_play(kwargs, message):
  with pytest.raises(ValueError, match=message):
    batched_env.BatchedVectorEnv(num_envs=2, **kwargs)


def test_a_learned_enemy_run_refuses_the_rendered_simulator():
  with pytest.raises(ValueError, match="batched simulator only"):
    config.TrainArgs(enemy_mode="learned", sim="rendered", gap_trials=0, sample_trials=0)
  with pytest.raises(ValueError, match="--gap-trials 0"):
    config.TrainArgs(enemy_mode="learned")
  with pytest.raises(ValueError, match="unknown enemy_mode"):
    config.TrainArgs(enemy_mode="learner")


def _args(out, **overrides):
  values = dict(config.QUICK_OVERRIDES, qg_steps=2000, qr_steps=1000, selfplay_rounds=2,
                selfplay_steps=800, selfplay_eval_trials=4, time_limit_steps=150,
                train_time_limit_steps=150, enemy_mode="learned", gap_trials=0,
                sample_trials=0, out=str(out))
  values.update(overrides)
  return config.TrainArgs(preset="quick", **values)


@pytest.fixture(scope="module")
def modules(tmp_path_factory):
  """Q^g and Q^r of seed 0, learned once for the self-play tests."""
  out = tmp_path_factory.mktemp("modules")
  args = _args(out)
  for name in ("qg", "qr"):
    tables.train_table(args, name, 0)
  return out


def _copy_modules(modules, out):
  (out / "qtables").mkdir(parents=True)
  for name in ("qg", "qr"):
    (out / "qtables" / f"{name}_seed0.npz").write_bytes(
        (modules / "qtables" / f"{name}_seed0.npz").read_bytes())


@pytest.mark.slow
def test_self_play_alternates_the_sides_and_writes_both_curves(modules, tmp_path):
  _copy_modules(modules, tmp_path)
  args = _args(tmp_path, selfplay_eval_trials=8, time_limit_steps=300)
  selfplay.train_selfplay(args, 0)
  assert jobs.table_job_done(args.out, "selfplay", 0)
  curve = selfplay.read_curves(args)[0]
  assert [(p["round"], p["side"]) for p in curve] == [
      (0, None), (1, "enemy"), (1, "robot"), (2, "enemy"), (2, "robot")]
  for point in curve[1:]:
    # The budget is spent a step of every simulation at a time.
    assert 800 <= point["learner_steps"] < 800 + args.num_envs and point["learner_trials"] == 16
  # The seeded held-out tests, 8 trials of 300 steps: no goal, and the enemy's
  # return is its contact steps a trial (+1 each): 74 of 2400 steps, then none, then 26.
  contacts = [74, 74, 0, 0, 26]
  assert [p["shoot_rate"] for p in curve] == [0.0] * 5
  assert [p["collisions_per_step"] for p in curve] == pytest.approx([c / 2400 for c in contacts])
  assert [p["enemy_return"] for p in curve] == pytest.approx([c / 8 for c in contacts])
  assert curve[-1]["step"] == sum(p["learner_steps"] for p in curve[1:])
  enemy = factories.load_table(args, "enemy", 0)
  assert enemy.shape == (N_C, 9)
  robot = qtable_io.load_qtable(run_folder.qtable_path(args.out, "selfplay_robot", 0)).values
  assert robot.shape == (N_C, 9)
  # The enemy then plays the run's learning and tests.
  env = factories.batched_env_for(args, "shoot_avoid", 2, 0, 0)
  assert env.enemy_mode == "learned"
  assert factories.batched_env_for(args, "avoid", 2, 0, 0).enemy_mode == "paper"


@pytest.mark.slow
def test_the_enemy_learns_that_the_robots_goals_cost_it(tmp_path):
  args = _args(tmp_path, selfplay_steps=3000)
  q_enemy = np.zeros((N_C, paper.NUM_ACTIONS))
  # A robot that drives straight on from behind the ball scores often.
  learned = selfplay._learn_half(args, "enemy", _table(paper.FORWARD_ACTION), q_enemy, 0, 1)
  assert learned["learner_shoot_rate"] > 10
  assert q_enemy.min() < 0  # Eq. 4 in place: -3 per goal, backed up.


@pytest.mark.slow
def test_interrupted_self_play_resumes_at_its_last_half(modules, tmp_path, monkeypatch):
  for name in ("reference", "interrupted"):
    _copy_modules(modules, tmp_path / name)
  reference = _args(tmp_path / "reference")
  selfplay.train_selfplay(reference, 0)
  interrupted = _args(tmp_path / "interrupted")
  learn_half = selfplay._learn_half
  calls = []

  def dies_in_the_third_half(*args, **kwargs):
    calls.append(1)
    if len(calls) == 3:
      raise KeyboardInterrupt
    return learn_half(*args, **kwargs)
  monkeypatch.setattr(selfplay, "_learn_half", dies_in_the_third_half)
  with pytest.raises(KeyboardInterrupt):
    selfplay.train_selfplay(interrupted, 0)
  assert not jobs.table_job_done(interrupted.out, "selfplay", 0)
  # As if killed between the halves' npz and the JSON written after it: the
  # JSON a half behind the tables.
  partial = selfplay._folder(interrupted.out, 0) / "curve_partial.json"
  partial.write_text(json.dumps(json.loads(partial.read_text())[:-1]))
  monkeypatch.setattr(selfplay, "_learn_half", learn_half)
  selfplay.train_selfplay(interrupted, 0)
  for table in ("enemy", "selfplay_robot"):
    np.testing.assert_array_equal(
        qtable_io.load_qtable(run_folder.qtable_path(reference.out, table, 0)).values,
        qtable_io.load_qtable(run_folder.qtable_path(interrupted.out, table, 0)).values)
  points = [{k: v for k, v in p.items() if k != "wall_s"} for p in
            selfplay.read_curves(interrupted)[0]]
  assert points == [{k: v for k, v in p.items() if k != "wall_s"}
                    for p in selfplay.read_curves(reference)[0]]
  assert math.isfinite(selfplay.read_curves(interrupted)[0][-1]["wall_s"])
