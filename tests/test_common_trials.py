"""Common random numbers: a seeded trial runs the same alone, in a batch, in
another slot and beside other trials, in both simulators, for every enemy."""

import numpy as np
import pytest

from mjsoccer import paper
from mjsoccer import tasks
from mjsoccer.perception import states as state_spaces
from mjsoccer.rollout import greedy
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.tasks.vector import DmControlVectorEnv
from mjsoccer.tasks.vector import TrialStart

TRIALS = 6
SEED = 31
HOLD, LIMIT = 30, 400
MISSION = 0.4  # Easy missions: robot, ball and enemy near one another.


def _tied_table(seed, n_states):
  """Q values with many ties, so that the trials' own tie-breaking matters."""
  return np.random.default_rng(seed).integers(0, 2, size=(n_states, paper.NUM_ACTIONS)).astype(float)


def _outcomes(env, q, key):
  return greedy.run_greedy(env, q, key=key, trials=TRIALS, seed=SEED, max_hold_steps=HOLD,
                           time_limit_steps=LIMIT, mission_distance=MISSION).outcomes


@pytest.mark.slow
@pytest.mark.parametrize("enemy_mode", ["paper", "goalkeeper", "static", "learned"])
def test_a_trial_alone_and_in_a_batch_of_others_runs_the_same(enemy_mode):
  table = {"enemy_table": _tied_table(1, state_spaces.N_STATES_C)} if enemy_mode == "learned" else {}
  q = _tied_table(2, state_spaces.N_STATES_C)

  def env_of(num_envs, seed):
    return BatchedVectorEnv("shoot_avoid", num_envs, seed=seed, enemy_mode=enemy_mode, **table)

  alone = [_outcomes(env_of(1, 0), q, "c")]
  # Batches of 4 and of 5 (each trial in another slot, beside other trials,
  # restarting at other times), with other generators for unseeded trials.
  batched = [_outcomes(env_of(n, seed), q, "c") for n, seed in ((4, 1), (5, 2))]
  for outcomes in batched:
    assert outcomes == alone[0]
  assert any(o.collisions for o in alone[0]) or enemy_mode != "paper"  # It met the enemy.
  assert len({o.decisions for o in alone[0]}) > 1  # The trials differ from each other.


@pytest.mark.slow
def test_the_rendered_simulator_runs_a_trial_the_same_alone_and_in_a_batch():
  q = _tied_table(3, state_spaces.N_STATES_C)

  def env_of(num_envs):
    return DmControlVectorEnv([tasks.load("shoot_avoid", seed=[9, i], state_source="projected",
                                          time_limit_steps=LIMIT) for i in range(num_envs)])

  assert _outcomes(env_of(1), q, "c") == _outcomes(env_of(3), q, "c")


def test_both_simulators_draw_a_seeded_trials_placement_side_and_enemy_key_alike():
  batched = BatchedVectorEnv("shoot_avoid", 3, seed=0)
  single = tasks.load("shoot_avoid", seed=0, state_source="projected")
  starts = [TrialStart(seed=[SEED, t]) for t in range(3)]
  batched.start_trials(np.arange(3), starts)
  keys = batched.physics.get_state()["enemy/keys"]
  for slot, start in enumerate(starts):
    single.task.reseed(start.seed)
    single.reset()
    assert single.task.trial_key == keys[slot]
    for name, pose in batched.physics.poses().items():
      np.testing.assert_allclose(pose[slot], single.physics.pose(name), atol=1e-9)
  assert len(set(keys.tolist())) == 3
