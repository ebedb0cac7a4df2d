"""The training simulator behind --sim batched: trials, states, checkpoints."""

import numpy as np
import pytest

from mjsoccer import tasks
from mjsoccer.rollout import greedy
from mjsoccer.rollout import loop
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.tasks.vector import DmControlVectorEnv
from mjsoccer.tasks.vector import TrialStart


def _random_actions(seed, steps, n):
  return np.random.default_rng(seed).integers(0, tasks.NUM_ACTIONS, size=(steps, n))


def test_a_seeded_trial_matches_the_projected_single_env_step_for_step():
  """Same placement, same actions, a still enemy: the same states and events."""
  batched = BatchedVectorEnv("shoot_avoid", 3, seed=0, enemy_mode="static")
  single = DmControlVectorEnv([tasks.load("shoot_avoid", seed=0, enemy_mode="static",
                                          state_source="projected", time_limit_steps=1000)])
  starts = [TrialStart(seed=[5, i]) for i in range(3)]
  batched.start_trials(np.arange(3), starts)
  actions = _random_actions(1, 150, 3)
  for env_index in range(3):
    single.start_trials(np.array([0]), [starts[env_index]])
    assert {k: v[env_index] for k, v in batched.observe().items()} == {
        k: v[0] for k, v in single.observe().items()}
  # Step env 2 of the batch against the single env (the batch steps all three).
  for step in actions:
    result = batched.step(step, np.ones(3, bool))
    expected = single.step(step[2:], np.ones(1, bool))
    for space in ("g", "r", "c"):
      assert result.states[space][2] == expected.states[space][0]
    assert result.goal[2] == expected.goal[0]
    assert result.collision[2] == expected.collision[0]


def test_checkpoint_restore_continues_bit_for_bit():
  def run(env, steps, seed):
    states = []
    for step in _random_actions(seed, steps, env.num_envs):
      states.append(env.step(step, np.ones(env.num_envs, bool)).states["c"])
    return np.array(states)

  env = BatchedVectorEnv("shoot_avoid", 4, seed=3)
  env.start_trials(np.arange(4), [TrialStart()] * 4)
  run(env, 40, seed=1)
  arrays, values = env.get_state()
  expected = run(env, 60, seed=2)
  env.start_trials(np.array([1]), [TrialStart()])
  after_reset = env.observe()

  restored = BatchedVectorEnv("shoot_avoid", 4, seed=99)
  restored.set_state(arrays, values)
  np.testing.assert_array_equal(run(restored, 60, seed=2), expected)
  restored.start_trials(np.array([1]), [TrialStart()])  # The placement generator too.
  for space, states in after_reset.items():
    np.testing.assert_array_equal(restored.observe()[space], states)


def test_greedy_tests_meet_the_same_placements_in_both_simulators():
  q = np.zeros((319, tasks.NUM_ACTIONS))
  q[:, 8] = 1.0  # Always both wheels forward: a deterministic policy.
  common = dict(key="g", trials=4, seed=11, max_hold_steps=30, time_limit_steps=60)
  batched = greedy.run_greedy(BatchedVectorEnv("shoot", 2, seed=0), q, **common)
  rendered_env = DmControlVectorEnv([tasks.load("shoot", seed=0, time_limit_steps=60)])
  rendered = greedy.run_greedy(rendered_env, q, **common)
  rendered_env.close()
  assert [o.steps for o in batched.outcomes] == [o.steps for o in rendered.outcomes]
  assert [o.success for o in batched.outcomes] == [o.success for o in rendered.outcomes]


@pytest.mark.parametrize("task, spaces", [("shoot", {"g"}), ("avoid", {"r"}),
                                           ("shoot_avoid", {"g", "r", "c"})])
def test_each_task_gives_its_own_state_spaces(task, spaces):
  env = BatchedVectorEnv(task, 2, seed=0)
  env.start_trials(np.arange(2), [TrialStart()] * 2)
  assert set(env.observe()) == spaces
  result = env.step(np.zeros(2, np.int64), np.ones(2, bool))
  assert set(result.states) == spaces and result.goal.shape == (2,)


@pytest.mark.slow
def test_runner_trains_on_the_batch_and_counts_every_step():
  env = BatchedVectorEnv("shoot", 8, seed=1)
  outcomes = []
  rng = np.random.default_rng(0)
  runner = loop.TrialRunner(env, key="g", decide=lambda s, d, ids: rng.integers(9, size=ids.size),
                            next_trial=lambda i: TrialStart(mission_distance=0.35),
                            on_trial_end=lambda i, o: outcomes.append(o), max_hold_steps=30,
                            time_limit_steps=50)
  runner.run(budget=2000)
  assert runner.total_steps == 2000
  assert sum(o.steps for o in outcomes) == 2000
  assert all(o.steps <= 50 for o in outcomes)


@pytest.mark.slow
def test_perceiving_only_the_running_scenes_changes_no_state_or_memory():
  """Stepping projects only the running scenes and a trial start only the
  started ones; perceiving every scene instead would give the same states
  and the same object memory (perception is idempotent on a still scene)."""
  lean = BatchedVectorEnv("shoot_avoid", 6, seed=4)
  full = BatchedVectorEnv("shoot_avoid", 6, seed=4)
  starts = [TrialStart(seed=[8, i]) for i in range(6)]
  for env in (lean, full):
    env.start_trials(np.arange(6), starts)
  running = np.array([True, False, True, True, False, True])
  for t, step in enumerate(_random_actions(3, 120, 6)):
    if t == 60:  # A restart mid-way: scene 1 starts again.
      for env in (lean, full):
        env.start_trials(np.array([1]), [TrialStart(seed=[8, 9])])
      full._perceive()
      running[1] = True
    lean.step(step, running)
    full.step(step, running)
    full._perceive()  # Every scene, still ones included.
    for space, states in full.observe().items():
      np.testing.assert_array_equal(lean.observe()[space], states)
  for name in lean._perception.memory.FIELDS:
    np.testing.assert_array_equal(getattr(lean._perception.memory, name),
                                  getattr(full._perception.memory, name))
