"""The batched physics: it follows the single dm_control task step for step,
its enemy follows the scalar enemy's rules and draws, and checkpoints resume
bit for bit."""

import io
import math

import mujoco
import numpy as np
import pytest

from mjsoccer import paper
from mjsoccer import tasks
from mjsoccer import trial_draws
from mjsoccer.bench import batched as batched_bench
from mjsoccer.tasks import enemy as enemy_lib
from mjsoccer.tasks import placement
from mjsoccer.tasks import soccer
from mjsoccer.tasks.batched import BatchedSoccerPhysics

POSE_TOLERANCE = 1e-9
FRAME_TOLERANCE = 1e-12
LONG_TRIALS = dict(time_limit_steps=10_000)

# Scenes of shoot_avoid, each (poses, scripted opening action, opening steps).
COLLISION = ({"robot": (0.0, -0.3, math.pi / 2), "ball": (0.6, 0.6, 0.0),
              "enemy": (0.0, 0.1, 0.0)}, paper.FORWARD_ACTION, 60)
GOAL = ({"robot": (0.0, 0.62, math.pi / 2), "ball": (0.0, 0.8, 0.0),
         "enemy": (0.7, -0.5, 0.3)}, paper.FORWARD_ACTION, 80)
WANDER = ({"robot": (-0.4, -0.2, 0.3), "ball": (0.1, 0.1, 0.0),
           "enemy": (0.4, 0.3, 2.0)}, paper.STOP_ACTION, 0)


def _stack(scenes):
  """{object: (len(scenes), 3)} from a list of {object: (x, y, yaw)}."""
  return {name: np.array([scene[name] for scene in scenes], float) for name in scenes[0]}


def _single_env(task, poses, **options):
  env = tasks.load(task, seed=0, **LONG_TRIALS, **options)
  env.reset()
  for name, (x, y, yaw) in poses.items():
    env.physics.set_pose(name, x, y, yaw)
  return env


def _current_kinematics(env):
  """The single env's data with kinematics at its current state (a copy)."""
  physics = env.physics
  data = mujoco.MjData(physics.model.ptr)
  data.qpos[:] = physics.data.qpos
  mujoco.mj_kinematics(physics.model.ptr, data)
  mujoco.mj_camlight(physics.model.ptr, data)
  return data


def _action_script(num_envs, steps, seed, openings=()):
  """(steps, num_envs) random actions, env i opening with openings[i] = (action, steps)."""
  rng = np.random.default_rng(seed)
  script = rng.integers(paper.NUM_ACTIONS, size=(steps, num_envs))
  for env_index, (action, opening_steps) in enumerate(openings):
    script[:opening_steps, env_index] = action
  return script


@pytest.mark.slow
def test_trajectories_and_events_match_the_single_env():
  """Collision, goal and wandering scenes in one batch, static enemies, 300 steps."""
  scenes = [COLLISION, GOAL, WANDER]
  steps = 300
  script = _action_script(len(scenes), steps, seed=4,
                          openings=[(action, n) for _, action, n in scenes])
  sims = BatchedSoccerPhysics("shoot_avoid", len(scenes), enemy_mode="static")
  sims.place(np.arange(len(scenes)), _stack([poses for poses, _, _ in scenes]))
  envs = [_single_env("shoot_avoid", poses, enemy_mode="static") for poses, _, _ in scenes]
  running = [True] * len(envs)
  seen = {"goal": set(), "collision": set()}
  for t in range(steps):
    events = sims.step(script[t])
    poses = sims.poses()
    cam_xpos, cam_xmat = sims.camera_poses()
    frames = sims.body_frames()
    for i, env in enumerate(envs):
      if not running[i]:
        continue
      ts = env.step(np.int32(script[t, i]))
      for name in env.physics.objects:
        np.testing.assert_allclose(poses[name][i], env.physics.pose(name), rtol=0,
                                   atol=POSE_TOLERANCE, err_msg=f"{name} env {i} step {t}")
      assert bool(ts.observation["goal_scored"]) == events.goal[i], (i, t)
      assert bool(ts.observation["collision"]) == events.collision[i], (i, t)
      for event in seen:
        if getattr(events, event)[i]:
          seen[event].add(i)
      data = _current_kinematics(env)
      np.testing.assert_allclose(cam_xpos[i], data.cam("robot/eye").xpos, atol=FRAME_TOLERANCE)
      np.testing.assert_allclose(cam_xmat[i], data.cam("robot/eye").xmat.reshape(3, 3),
                                 atol=FRAME_TOLERANCE)
      for name, body in (("enemy", "enemy/chassis"), ("ball", "ball"), ("robot", "robot/chassis")):
        np.testing.assert_allclose(frames[name][0][i], data.body(body).xpos, atol=FRAME_TOLERANCE)
        np.testing.assert_allclose(frames[name][1][i], data.body(body).xmat.reshape(3, 3),
                                   atol=FRAME_TOLERANCE)
      running[i] = not ts.last()
  assert seen == {"goal": {1}, "collision": {0}}
  assert running == [True, False, True]  # The goal ended the second trial.


@pytest.mark.slow
@pytest.mark.parametrize("task", ["shoot", "avoid"])
def test_tasks_without_ball_or_enemy_match_the_single_env(task):
  kind = soccer.TASK_KINDS[task]
  poses = placement.random_placements(np.random.default_rng(5), 3, with_ball=kind.with_ball,
                                      with_enemy=kind.with_enemy)
  sims = BatchedSoccerPhysics(task, 3, enemy_mode="static")
  sims.place(np.arange(3), poses)
  envs = [_single_env(task, {n: p[i] for n, p in poses.items()}, enemy_mode="static")
          for i in range(3)]
  script = _action_script(3, 100, seed=6)
  for t in range(100):
    events = sims.step(script[t])
    assert not events.goal.any() or kind.with_ball
    assert not events.collision.any() or kind.with_enemy
    for i, env in enumerate(envs):
      env.step(np.int32(script[t, i]))
      for name in env.physics.objects:
        np.testing.assert_allclose(sims.poses()[name][i], env.physics.pose(name), atol=POSE_TOLERANCE)


@pytest.mark.slow
def test_paper_enemy_of_a_batch_of_one_matches_the_single_env():
  """The same draws from the same trial key: the chase and the random moves agree."""
  poses = {"robot": (0.0, -0.5, 0.0), "enemy": (0.0, 0.3, -math.pi / 2)}  # In its view.
  env = _single_env("avoid", poses, enemy_mode="paper")
  sims = BatchedSoccerPhysics("avoid", 1, enemy_mode="paper")
  sims.place(np.arange(1), _stack([poses]), [env.task.trial_key])
  script = _action_script(1, 300, seed=8)
  moved = 0.0
  for t in range(300):
    events = sims.step(script[t])
    ts = env.step(np.int32(script[t, 0]))
    np.testing.assert_allclose(sims.poses()["enemy"][0], env.physics.pose("enemy"),
                               atol=POSE_TOLERANCE, err_msg=f"step {t}")
    assert bool(ts.observation["collision"]) == events.collision[0]
    moved = max(moved, math.dist(env.physics.pose("enemy")[:2], poses["enemy"][:2]))
  assert moved > 0.2  # The enemy did move.


def _random_scenes(rng, count, with_ball=True):
  def poses():
    return np.column_stack([rng.uniform(-0.9, 0.9, (count, 2)), rng.uniform(-math.pi, math.pi, count)])
  enemy = poses()
  # Half the robots right in front of their enemy, so that some are in view.
  robot = poses()
  ahead = rng.random(count) < 0.5
  robot[ahead, 0] = enemy[ahead, 0] + 0.5 * np.cos(enemy[ahead, 2])
  robot[ahead, 1] = enemy[ahead, 1] + 0.5 * np.sin(enemy[ahead, 2] + rng.normal(0, 0.2, ahead.sum()))
  return enemy_lib.Scenes(enemy=enemy, robot=robot, ball=poses() if with_ball else None)


def _scene(scenes, i):
  ball = None if scenes.ball is None else tuple(scenes.ball[i])
  return enemy_lib.Scene(enemy=tuple(scenes.enemy[i]), robot=tuple(scenes.robot[i]), ball=ball)


def test_batched_paper_enemy_follows_the_scalar_rules_and_each_trials_own_draws():
  """Envs decide every DECISION_STEPS steps since their reset; decision k of the
  trial keyed K flips uniforms(K, k, COIN) and moves integers(K, k, MOVE, 9),
  as the scalar enemy of the same key does, whatever the other envs do."""
  count, steps = 7, 70
  rng = np.random.default_rng(0)
  keys = np.arange(100, 100 + count)
  resets = {0: (np.arange(count), keys), 23: (np.array([1, 4]), np.array([7, 8])),
            40: (np.array([2]), np.array([9]))}
  batch = enemy_lib.BatchedPaperEnemy(count)
  scalars = [enemy_lib.PaperEnemy() for _ in range(count)]
  last_reset = np.zeros(count, int)
  decisions = np.zeros(count, int)
  key_of = np.zeros(count, int)
  current_coin = np.ones(count)
  chased = 0
  for t in range(steps):
    if t in resets:
      ids, new_keys = resets[t]
      batch.reset(ids, new_keys)
      last_reset[ids], key_of[ids], decisions[ids] = t, new_keys, 0
      for i, key in zip(ids, new_keys):
        scalars[i].reset(int(key))
    deciding = np.flatnonzero((t - last_reset) % enemy_lib.DECISION_STEPS == 0)
    coins = trial_draws.uniforms(key_of[deciding], decisions[deciding], trial_draws.COIN_STREAM)
    moves = trial_draws.integers(key_of[deciding], decisions[deciding], trial_draws.MOVE_STREAM,
                                 paper.NUM_ACTIONS)
    decisions[deciding] += 1
    current_coin[deciding] = coins
    scenes = _random_scenes(rng, count)
    motors = batch.motors(scenes)
    sees = batch.sees_robot(scenes)
    for k, i in enumerate(deciding):
      if not (coins[k] < enemy_lib.CHASE_PROBABILITY and sees[i]):  # The drawn random move.
        assert tuple(motors[i]) == tuple(paper.MOTOR_SIGNS[moves[k]]), (t, i)
    for i in range(count):
      assert tuple(motors[i]) == scalars[i].motors(_scene(scenes, i)), (t, i)
    chasing = current_coin < enemy_lib.CHASE_PROBABILITY
    chased += int((chasing & sees).sum())
  assert chased > 10  # The scenes exercised the chase.


def test_the_calibrated_enemy_is_the_papers_at_its_calibrated_speed():
  """The same decisions and draws as the paper's enemy, every wheel command
  times CALIBRATED_SPEED, batched and scalar alike; and in the physics it runs
  straight at that fraction of the robot's speed (and spins slower: the wheels'
  friction makes a spin's rate less than proportional)."""
  count, speed = 5, enemy_lib.CALIBRATED_SPEED
  assert 0 < speed < 1
  rng = np.random.default_rng(3)
  keys = np.arange(40, 40 + count)
  paper_enemy, calibrated = enemy_lib.BatchedPaperEnemy(count), enemy_lib.make_batched_enemy(
      "calibrated", count)
  scalars = [enemy_lib.make_enemy("calibrated") for _ in range(count)]
  for batch in (paper_enemy, calibrated):
    batch.reset(np.arange(count), keys)
  for scalar, key in zip(scalars, keys):
    scalar.reset(int(key))
  moved = 0
  for _ in range(60):
    scenes = _random_scenes(rng, count)
    full, slow = paper_enemy.motors(scenes), calibrated.motors(scenes)
    np.testing.assert_array_equal(slow, speed * full)
    for i in range(count):
      assert scalars[i].motors(_scene(scenes, i)) == tuple(slow[i])
    moved += int(np.abs(full).sum() > 0)
  assert moved > 50
  from mjsoccer.studies import avoidance
  figures = avoidance.speeds(steps=45)
  robot, slow_enemy = figures["robot"], figures["calibrated enemy"]
  assert slow_enemy["straight"]["speed_m_s"] == pytest.approx(
      speed * robot["straight"]["speed_m_s"], rel=0.05)
  assert 0 < slow_enemy["spin"]["turn_deg_s"] < robot["spin"]["turn_deg_s"]
  with pytest.raises(ValueError, match="enemy speed=1.5 must be a fraction"):
    enemy_lib.BatchedPaperEnemy(1, speed=1.5)


def test_a_trials_enemy_draws_do_not_depend_on_its_slot_or_neighbours():
  """The same key in slot 0 of a batch of one and in slot 5 of a batch of 9
  beside other trials: the same motors, step for step."""
  rng = np.random.default_rng(3)
  alone, crowd = enemy_lib.BatchedPaperEnemy(1), enemy_lib.BatchedPaperEnemy(9)
  alone.reset(np.array([0]), np.array([424242]))
  crowd.reset(np.arange(9), np.array([1, 2, 3, 4, 5, 424242, 6, 7, 8]))
  for t in range(90):
    scenes = _random_scenes(rng, 9)
    if t == 31:  # A neighbour starts a new trial mid-way.
      crowd.reset(np.array([2]), np.array([99]))
    one = enemy_lib.Scenes(enemy=scenes.enemy[5:6], robot=scenes.robot[5:6], ball=scenes.ball[5:6])
    np.testing.assert_array_equal(alone.motors(one)[0], crowd.motors(scenes)[5], err_msg=str(t))


def test_a_paused_scenes_enemy_stands_still_with_it():
  """Scene 1 paused for 20 steps mid-trial, then resumed: its enemy's motors
  are those of a scene never paused (decision clock and draws included)."""
  rng = np.random.default_rng(4)
  steady, paused = enemy_lib.BatchedPaperEnemy(2), enemy_lib.BatchedPaperEnemy(2)
  for enemy in (steady, paused):
    enemy.reset(np.arange(2), np.array([11, 12]))
  seen = [_random_scenes(rng, 2) for _ in range(60)]
  expected = [steady.motors(scenes)[1] for scenes in seen]
  resumed = []
  for t in range(80):
    active = np.array([True, not 20 <= t < 40])
    scenes = seen[len(resumed)] if active[1] else _random_scenes(rng, 2)
    motors = paused.motors(scenes, active)
    if active[1]:
      resumed.append(motors[1])
  np.testing.assert_array_equal(resumed, expected)


def test_trial_draws_are_uniform_and_differ_between_keys_and_streams():
  keys = np.arange(20000)
  coins = trial_draws.uniforms(keys, np.zeros_like(keys), trial_draws.COIN_STREAM)
  assert 0 <= coins.min() and coins.max() < 1
  assert abs(coins.mean() - 0.5) < 0.01 and abs(np.mean(coins < 0.5) - 0.5) < 0.01
  moves = trial_draws.integers(keys, np.ones_like(keys), trial_draws.MOVE_STREAM, 9)
  np.testing.assert_allclose(np.bincount(moves, minlength=9) / keys.size, 1 / 9, atol=0.01)
  other = trial_draws.uniforms(keys, np.zeros_like(keys), trial_draws.TIE_STREAM)
  assert abs(np.corrcoef(coins, other)[0, 1]) < 0.03
  assert np.unique(coins).size == keys.size


@pytest.mark.parametrize("mode", ["goalkeeper", "static"])
def test_batched_goalkeeper_and_static_enemy_match_the_scalar_ones(mode):
  rng = np.random.default_rng(1)
  batch = enemy_lib.make_batched_enemy(mode, 50)
  scalar = enemy_lib.make_enemy(mode)
  moves = set()
  for _ in range(5):
    scenes = _random_scenes(rng, 50)
    motors = batch.motors(scenes)
    for i in range(50):
      assert tuple(motors[i]) == scalar.motors(_scene(scenes, i))
      moves.add(tuple(motors[i]))
  assert len(moves) >= (5 if mode == "goalkeeper" else 1)


def _placed(task="shoot_avoid", num_envs=6, seed=0, **kwargs):
  sims = BatchedSoccerPhysics(task, num_envs, **kwargs)
  kind = sims.kind
  rng = np.random.default_rng(seed)
  sims.place(np.arange(num_envs), placement.random_placements(
      rng, num_envs, with_ball=kind.with_ball, with_enemy=kind.with_enemy),
      rng.integers(2**63, size=num_envs))
  return sims


def _trace(sims, script):
  trace = []
  for step_actions in script:
    events = sims.step(step_actions)
    trace.append((sims.batch.bind("qpos").copy(), events.goal, events.collision,
                  *sims.camera_poses()))
  return trace


def test_get_state_and_set_state_continue_bit_for_bit():
  script = _action_script(6, 80, seed=3)
  script[:, ::2] = paper.FORWARD_ACTION  # Some robots drive into things.
  original = _placed(enemy_mode="paper", seed=2)
  original.place([0], _stack([COLLISION[0]]))
  _trace(original, script[:30])
  buffer = io.BytesIO()
  np.savez(buffer, **original.get_state())
  buffer.seek(0)
  saved = dict(np.load(buffer))  # No pickling needed.
  continued = _trace(original, script[30:])
  restored = BatchedSoccerPhysics("shoot_avoid", 6, enemy_mode="paper")
  restored.set_state(saved)
  resumed = _trace(restored, script[30:])
  original.set_state(saved)  # Back in time on a batch that has moved on.
  rewound = _trace(original, script[30:])
  for trace in (resumed, rewound):
    for expected, actual in zip(continued, trace):
      for a, b in zip(expected, actual):
        np.testing.assert_array_equal(a, b)
  assert any(collision.any() for _, _, collision, _, _ in continued)


def test_place_of_a_subset_starts_those_trials_and_leaves_the_others_untouched():
  sims = _placed(num_envs=5, seed=1)
  script = _action_script(5, 20, seed=2)
  _trace(sims, script)
  before = sims.get_state()
  ids = np.array([3, 1])  # Any order; rows of poses follow it.
  poses = {"robot": np.array([[0.1, -0.2, 0.5], [-0.3, 0.4, -1.0]]),
           "ball": np.array([[0.5, 0.5, 0.0], [0.0, 0.0, 0.0]]),
           "enemy": np.array([[-0.6, -0.6, 0.0], [0.6, -0.6, 3.0]])}
  sims.place(ids, poses)
  after = sims.get_state()
  others = [0, 2, 4]
  np.testing.assert_array_equal(after["physics"][others], before["physics"][others])
  for key in ("enemy/steps_left", "enemy/chasing", "enemy/random_motors", "enemy/keys",
              "enemy/decisions"):
    np.testing.assert_array_equal(after[key][others], before[key][others])
  np.testing.assert_array_equal(after["enemy/steps_left"][ids], 0)
  for name, pose in poses.items():
    np.testing.assert_allclose(sims.poses()[name][ids], pose, atol=1e-12)
  data = sims.batch.get_data(3)
  assert data.time == 0 and not data.qvel.any() and not data.ctrl.any()
  assert not data.qacc_warmstart.any()


def test_stepping_a_subset_freezes_the_others_and_keeps_the_active_futures():
  script = _action_script(6, 60, seed=4)
  script[:, ::2] = paper.FORWARD_ACTION
  everyone = _placed(enemy_mode="paper", seed=5)
  everyone.place([0], _stack([COLLISION[0]]))
  subset = _placed(enemy_mode="paper", seed=5)
  subset.place([0], _stack([COLLISION[0]]))
  active = np.array([True, False, True, True, False, True])
  frozen = subset.batch.bind("qpos").copy()[~active]
  saw_collision = False
  for step_actions in script:
    expected = everyone.step(step_actions)
    events = subset.step(step_actions, active=active)
    qpos = subset.batch.bind("qpos")
    np.testing.assert_array_equal(qpos[active], everyone.batch.bind("qpos")[active])
    np.testing.assert_array_equal(qpos[~active], frozen)
    np.testing.assert_array_equal(events.collision, expected.collision & active)
    np.testing.assert_array_equal(events.goal, expected.goal & active)
    saw_collision |= bool(events.collision.any())
  assert saw_collision
  none = subset.step(script[0], active=np.zeros(6, bool))
  assert not none.goal.any() and not none.collision.any()
  np.testing.assert_array_equal(subset.batch.bind("qpos")[~active], frozen)
  with pytest.raises(ValueError, match="active has shape"):
    subset.step(script[0], active=np.ones(5, bool))


def test_the_batch_keeps_the_tasks_timestep_and_substeps():
  sims = BatchedSoccerPhysics("shoot_avoid", 2)
  assert sims.substeps == 5
  assert sims.model.opt.timestep == pytest.approx(1 / 150, rel=1e-12)
  assert sims.model.opt.timestep * sims.substeps == pytest.approx(soccer.CONTROL_TIMESTEP)
  # The dm_control task steps as many of the same physics steps a control step.
  env = soccer.load("shoot_avoid", seed=0, state_source="projected")
  env.reset()
  start = env.physics.data.time
  env.step(4)
  assert env.physics.model.opt.timestep == sims.model.opt.timestep
  assert env.physics.data.time - start == pytest.approx(sims.substeps * sims.model.opt.timestep)


@pytest.mark.parametrize("make,message", [
    (lambda: BatchedSoccerPhysics("shot", 4),
     "unknown task 'shot'; choose one of: shoot, avoid, shoot_avoid"),
    (lambda: BatchedSoccerPhysics("shoot", 0), "num_envs=0 is invalid; use an integer >= 1"),
    (lambda: BatchedSoccerPhysics("shoot", 2.5), r"num_envs=2.5 is invalid"),
    (lambda: BatchedSoccerPhysics("avoid", 2, enemy_mode="hunter"),
     "unknown enemy_mode 'hunter'; choose one of: paper, calibrated, static, goalkeeper"),
])
def test_bad_construction_is_refused_clearly(make, message):
  with pytest.raises(ValueError, match=message):
    make()


@pytest.mark.parametrize("robot_actions,message", [
    (np.zeros(3, int), r"robot_actions has shape \(3,\).*use \(4,\) integers in \[0, 9\)"),
    (np.zeros((4, 1), int), r"robot_actions has shape \(4, 1\)"),
    (np.zeros(4), r"dtype float64; use \(4,\) integers"),
    (np.array([0, 9, 1, 2]), r"action 9 is invalid; use integers in \[0, 9\)"),
    (np.array([0, -1, 1, 2]), r"action -1 is invalid"),
])
def test_bad_actions_are_refused_clearly(robot_actions, message):
  sims = _placed(num_envs=4)
  with pytest.raises(ValueError, match=message):
    sims.step(robot_actions)


def test_bad_placements_and_states_are_refused_clearly():
  sims = BatchedSoccerPhysics("shoot_avoid", 3)
  with pytest.raises(ValueError, match=r"simulations \[0, 1, 2\] were never placed; call place"):
    sims.step(np.zeros(3, int))
  good = {"robot": np.zeros((1, 3)), "ball": np.full((1, 3), 0.5), "enemy": np.full((1, 3), -0.5)}
  with pytest.raises(ValueError, match="poses has ball, robot; give .* for each of: robot, ball, enemy"):
    sims.place([0], {k: good[k] for k in ("robot", "ball")})
  with pytest.raises(ValueError, match=r"poses\['robot'\] has shape \(2, 3\); use \(1, 3\)"):
    sims.place([0], {**good, "robot": np.zeros((2, 3))})
  with pytest.raises(ValueError, match="pose .* of 'ball' is off the field"):
    sims.place([0], {**good, "ball": np.array([[3.0, 0.0, 0.0]])})
  with pytest.raises(ValueError, match=r"ids must be in \[0, 3\)"):
    sims.place([5], good)
  with pytest.raises(ValueError, match="ids must not repeat"):
    sims.place([1, 1], {k: np.repeat(v, 2, axis=0) for k, v in good.items()})
  with pytest.raises(ValueError, match="has no enemy; leave enemy_motors None"):
    _placed("shoot", 2).step(np.zeros(2, int), enemy_motors=np.zeros((2, 2)))
  with pytest.raises(ValueError, match=r"enemy_motors has shape \(2,\); use \(3, 2\)"):
    _placed(num_envs=3).step(np.zeros(3, int), enemy_motors=np.zeros(2))
  with pytest.raises(ValueError, match=r"state is of task 'avoid'.*BatchedSoccerPhysics\(task='avoid'\)"):
    sims.set_state(_placed("avoid", 3).get_state())
  with pytest.raises(ValueError, match=r"state\['physics'\] has shape \(2, .*\(num_envs"):
    sims.set_state(_placed("shoot_avoid", 2).get_state())


def test_scripted_enemy_motors_drive_the_enemy():
  sims = _placed(num_envs=2, enemy_mode="paper")
  start = sims.poses()["enemy"]
  for _ in range(30):
    sims.step(np.full(2, paper.STOP_ACTION), enemy_motors=np.array([[1.0, 1.0], [0.0, 0.0]]))
  moved = np.hypot(*(sims.poses()["enemy"][:, :2] - start[:, :2]).T)
  assert moved[0] > 0.15 and moved[1] < 1e-3


def test_random_placements_are_random_placement_in_a_row():
  stacked = placement.random_placements(np.random.default_rng(4), 3, with_ball=True, with_enemy=True)
  rng = np.random.default_rng(4)
  for i in range(3):
    one = placement.random_placement(rng, with_ball=True, with_enemy=True)
    for name, pose in one.items():
      assert tuple(stacked[name][i]) == pose


def test_benchmarks_report_positive_rates():
  assert batched_bench.bare_batch_steps_per_s("shoot_avoid", 4, 1, steps=3) > 0
  assert batched_bench.batched_physics_steps_per_s("shoot_avoid", 4, 1, steps=3) > 0
  assert batched_bench.single_data_steps_per_s("shoot_avoid", steps=3) > 0
  row = batched_bench.compare("avoid", 4, 1, steps=4)
  assert row["batched_over_bare"] > 0


def test_a_diverged_simulation_is_a_fault_of_its_own_and_can_be_placed_again():
  sims = _placed(num_envs=3)
  sims.batch.bind("qvel")[1, 0] = np.inf
  events = sims.step(np.zeros(3, int))
  np.testing.assert_array_equal(events.fault, [False, True, False])
  assert sims.warnings(1) == ["mjWARN_BADQVEL"] and sims.warnings(0) == []
  assert not events.goal[1] and not events.collision[1]
  sims.step(np.zeros(3, int), active=np.array([True, False, True]))  # The others go on.
  with pytest.raises(ValueError, match=r"simulations \[1\] were never placed"):
    sims.step(np.zeros(3, int))
  sims.place([1], placement.random_placements(np.random.default_rng(0), 1, with_ball=True,
                                              with_enemy=True))
  sims.step(np.zeros(3, int))
  assert np.isfinite(sims.batch.bind("qpos")).all()
