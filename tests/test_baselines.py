"""Tests of the baseline policies: ground truth, and the S^g-only ones."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from mjsoccer import paper
from mjsoccer import run_folder
from mjsoccer.baselines import evaluate
from mjsoccer.baselines import ground_truth
from mjsoccer.baselines import state_policy
from mjsoccer.perception import states
from mjsoccer.stats import wilson_interval


def _g(ball, goal) -> int:
  return states.encode_g(ball, goal)


BALL_CENTER_LARGE = states.visible_code(states.CENTER, states.LARGE)
BALL_CENTER_MEDIUM = states.visible_code(states.CENTER, states.MEDIUM)
BALL_LOST_LEFT = states.BALL_LOST_LEFT
GOAL_CENTER = states.goal_visible_code(states.CENTER, states.MEDIUM, 1)
GOAL_LOST_LEFT = states.GOAL_LOST_LEFT


# Ground truth -----------------------------------------------------------------


@pytest.mark.slow
def test_ground_truth_scores_most_easy_missions():
  args = evaluate.EvaluateArgs(policy="ground_truth", trials=5, mission_distance=0.6,
                               time_limit_steps=400)
  result = evaluate.evaluate(args)
  assert result["successes"] >= 4  # 99 of 100 such missions score (report).


def test_ground_truth_kicks_along_the_shot_line_from_behind_the_ball():
  # Ball straight in front of the goal, robot 0.2 m behind it facing the goal.
  ball = (0.0, 0.5, 0.0)
  assert ground_truth.ground_truth_action((0.0, 0.3, math.pi / 2), ball) == (
      paper.FORWARD_ACTION)
  # Facing away, it turns (spins) first.
  action = ground_truth.ground_truth_action((0.0, 0.3, -math.pi / 2), ball)
  assert tuple(paper.MOTOR_SIGNS[action]) in {(1, -1), (-1, 1)}


def test_ground_truth_goes_round_a_ball_it_faces_from_the_goal_side():
  # Robot between ball and goal, facing the ball: it must not drive at it.
  ball = (0.0, 0.0, 0.0)
  robot = (0.0, 0.3, -math.pi / 2)
  heading = ground_truth.heading(robot, ball)
  to_ball = -math.pi / 2
  assert abs(math.remainder(heading - to_ball, 2 * math.pi)) > math.radians(30)


# State policies -----------------------------------------------------------------


class _NoPhysics:
  """An environment that fails if anything reads it."""

  def __getattr__(self, name):
    raise AssertionError(f"the state policy read env.{name}")


@pytest.mark.parametrize("policy", ["state", "state_memoryless"])
def test_state_policies_decide_from_the_state_alone(policy):
  _, choose, max_hold = evaluate.make_decider(policy, _NoPhysics())
  assert max_hold == 30
  for state in range(states.N_STATES_G):
    assert 0 <= choose(None, state) < paper.NUM_ACTIONS


def test_memoryless_policy_is_a_pure_function_of_the_state():
  policy = state_policy.MemorylessPolicy()
  rng = np.random.default_rng(0)
  history = rng.integers(states.N_STATES_G, size=500)
  chosen = [policy(int(s)) for s in history]
  np.testing.assert_array_equal(chosen, policy.table[history])
  np.testing.assert_array_equal(policy.table, state_policy.memoryless_table())
  with pytest.raises(ValueError, match="319"):
    state_policy.MemorylessPolicy(np.zeros(5, np.int64))


def test_memoryless_policy_searches_kicks_and_edges_round_the_ball():
  policy = state_policy.MemorylessPolicy()
  assert policy(_g(BALL_LOST_LEFT, GOAL_CENTER)) == state_policy.SPIN_LEFT
  assert policy(_g(BALL_CENTER_LARGE, GOAL_CENTER)) == paper.FORWARD_ACTION
  # Goal lost to the left: keep the ball in the left third and drive on,
  # which passes it on its right; back straight out when it is near.
  ball_left_medium = states.visible_code(states.LEFT, states.MEDIUM)
  assert policy(_g(ball_left_medium, GOAL_LOST_LEFT)) == paper.FORWARD_ACTION
  assert policy(_g(BALL_CENTER_MEDIUM, GOAL_LOST_LEFT)) == state_policy.SPIN_RIGHT
  assert policy(_g(BALL_CENTER_LARGE, GOAL_LOST_LEFT)) == state_policy.BACKWARD
  # Mirrored for a goal on the right.
  ball_right_medium = states.visible_code(states.RIGHT, states.MEDIUM)
  assert policy(_g(ball_right_medium, states.GOAL_LOST_RIGHT)) == paper.FORWARD_ACTION
  assert policy(_g(BALL_CENTER_MEDIUM, states.GOAL_LOST_RIGHT)) == state_policy.SPIN_LEFT


def test_orbit_policy_backs_off_turns_away_from_the_goal_passes_and_looks_back():
  policy = state_policy.OrbitPolicy()
  near_ball_goal_left = _g(BALL_CENTER_LARGE, GOAL_LOST_LEFT)
  assert policy(near_ball_goal_left) == state_policy.BACKWARD
  # At the "large" border it spins right, away from the goal's side ...
  assert policy(_g(BALL_CENTER_MEDIUM, GOAL_LOST_LEFT)) == state_policy.SPIN_RIGHT
  # ... and the same blind state needs two different actions: pass, then look.
  ball_lost = _g(BALL_LOST_LEFT, GOAL_LOST_LEFT)
  assert policy(ball_lost) == paper.FORWARD_ACTION
  assert policy(ball_lost) == state_policy.SPIN_LEFT
  # Lined up again: it drives through the ball.
  assert policy(_g(BALL_CENTER_MEDIUM, GOAL_CENTER)) == paper.FORWARD_ACTION
  policy.reset()
  assert policy.phase == state_policy.REACT


# Command line -----------------------------------------------------------------


@pytest.mark.slow
def test_evaluate_command_prints_the_rate_and_its_interval():
  command = [sys.executable, "-m", "mjsoccer.baselines.evaluate", "--policy", "state",
             "--trials", "2", "--mission-distance", "0.3", "--time-limit-steps", "150"]
  done = subprocess.run(command, capture_output=True, text=True, timeout=120, check=True)
  result = json.loads(done.stdout)
  assert result["args"]["trials"] == 2 and result["args"]["mission_distance"] == 0.3
  # The seeded missions: the orbit policy scores one of the two, in 108 steps.
  assert (result["successes"], result["mean_steps_to_shoot"]) == (1, 108.0)
  interval = wilson_interval(1, 2)
  assert result["shoot_rate"] == 0.5
  assert result["interval_95"] == [interval.low, interval.high]


def test_evaluate_rejects_an_unknown_policy():
  with pytest.raises(ValueError, match="unknown policy 'oracle'"):
    evaluate.EvaluateArgs(policy="oracle")


@pytest.mark.slow
def test_reference_rows_run_every_policy_on_the_batched_common_trials(tmp_path):
  from mjsoccer import files
  from mjsoccer.training import config
  from mjsoccer.training import evaluation
  args = config.TrainArgs(out=str(tmp_path), eval_trials=8, easy_eval_distance=0.3,
                          time_limit_steps=400, num_envs=8)
  goals = {}
  for policy in evaluate.POLICIES:
    evaluation.evaluate_reference(args, policy, "easy")
    trials = files.read_json(run_folder.reference_path(args.out, policy, "easy"))
    assert len(trials) == 8
    goals[policy] = sum(t["success"] for t in trials)
  assert goals["ground_truth"] >= 7  # It reads the true poses every step.
  assert goals["state"] >= 5


def test_the_stochastic_shadow_draws_each_state_from_its_row():
  from mjsoccer.baselines import shadow
  probabilities = np.eye(9)[state_policy.memoryless_table()]
  probabilities[7] = 0.0
  probabilities[7, [2, 5]] = [0.25, 0.75]
  policy = shadow.ShadowPolicy(probabilities, np.random.default_rng(0))
  draws = np.array([policy(7) for _ in range(4000)])
  assert set(draws.tolist()) == {2, 5}
  assert abs((draws == 5).mean() - 0.75) < 0.03
  assert all(policy(s) == state_policy.memoryless_table()[s] for s in (0, 50, 318))
  with pytest.raises(ValueError, match="probabilities"):
    shadow.ShadowPolicy(np.full((319, 9), 0.5), np.random.default_rng(0))


@pytest.mark.slow
def test_a_shadow_fit_counts_the_orbit_policys_won_trials(tmp_path):
  from mjsoccer.baselines import shadow
  probabilities, figures = shadow.fit_shadow(trials=8, seed=3)
  shadow.check_probabilities(probabilities)
  assert figures["goals"] >= 1 and figures["decisions"] > 0
  again, _ = shadow.fit_shadow(trials=8, seed=3)
  np.testing.assert_array_equal(probabilities, again)  # A pure function of the seed.
  shipped = shadow.load_shadow()
  mixed = ((shipped > 0).sum(axis=1) > 1).sum()
  assert mixed > 10  # The shipped fit is stochastic where the orbit's memory mattered.
  with pytest.raises(FileNotFoundError, match="fit one"):
    shadow.load_shadow(tmp_path / "none.npz")
