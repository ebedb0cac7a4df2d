"""Easy missions along the orbit: does Q^g learn the orbit when it starts inside it?

Learning from easy missions ([8]) starts the robot near the goal and moves
the start out as it succeeds. This study moves the start back along the
hand-written orbit policy's own won trials instead (a reverse curriculum): a
mission at level L starts the robot and the ball where the orbit stood at a
decision at most L control steps before its goal (the poses only, at rest;
the learner never sees the orbit's actions). L grows by ``--grow`` each time
a cohort of ``--window`` such trials succeeds at ``--threshold``; past 1000
steps the missions give way to random starts. A share ``--random-mix`` of the
training trials starts at random throughout, ``--lem-mix`` from the paper's
easy missions (their own curriculum).

Q^g learns on ``--design`` by eqs. 4-6 with the run's devices and the
discount ``--gamma`` per control step (0.999 keeps the orbit: docs/learning.md,
section 15). Reported: the greedy policy from random starts at three points
of training (300 trials placed as the memory-design study's), on the
missions' own starts at four levels, and what it reaches from random starts
(the ball ever seen, ever large).

  python -m mjsoccer.studies.orbit_missions --steps 1500000
"""

from __future__ import annotations

import pathlib

import numpy as np

from mjsoccer.baselines import state_policy
from mjsoccer.baselines.memory_proxy import FIT_SEED
from mjsoccer.learners import holding
from mjsoccer.perception import memory
from mjsoccer.rollout import loop
from mjsoccer.studies import output
from mjsoccer.studies.memory_designs import TEST_SEED
from mjsoccer.studies.memory_designs import test_q
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.tasks.memory_env import with_memory
from mjsoccer.tasks.vector import TrialStart
from mjsoccer.training import config
from mjsoccer.training import factories
from mjsoccer.training.curriculum import Curriculum

FULL_LEVEL = 1000  # Past this many steps to the goal, a mission is a whole trial.
BANK_LEVELS = (60, 200, 455, FULL_LEVEL)


def orbit_bank(trials: int, seed: int = FIT_SEED) -> dict[str, np.ndarray]:
  """The poses at every decision of the orbit policy's won trials in shoot,
  with the control steps each had left to its goal."""
  env = BatchedVectorEnv("shoot", min(128, trials), seed=[seed, 1])
  n = env.num_envs
  policies, decisions = [None] * n, [[] for _ in range(n)]
  steps = np.zeros(n, np.int64)
  counter = iter(range(trials))
  robot, ball, remaining = [], [], []

  def next_trial(index):
    trial = next(counter, None)
    if trial is None:
      return None
    policies[index], decisions[index] = state_policy.OrbitPolicy(), []
    return TrialStart(seed=[seed, trial])

  def decide(all_states, decision, ids):
    poses = env.physics.poses()
    for index in ids.tolist():
      decisions[index].append((int(steps[index]), poses["robot"][index].copy(),
                               poses["ball"][index].copy()))
    return np.array([policies[i](int(decision[i])) for i in ids.tolist()], np.int64)

  def on_step(batch: loop.StepBatch):
    steps[:] = batch.step

  def on_trial_end(index, outcome):
    if outcome.success:
      for step, robot_pose, ball_pose in decisions[index]:
        robot.append(robot_pose)
        ball.append(ball_pose)
        remaining.append(outcome.steps - step)

  loop.TrialRunner(env, key="g", decide=decide, next_trial=next_trial,
                   on_trial_end=on_trial_end, max_hold_steps=holding.DEFAULT_MAX_HOLD_STEPS,
                   time_limit_steps=FULL_LEVEL, on_step=on_step).run()
  env.close()
  return dict(robot=np.array(robot), ball=np.array(ball), remaining=np.array(remaining))


class OrbitMissions:
  """The reverse curriculum's level, promoted on cohorts as `Curriculum` is."""

  def __init__(self, bank: dict, level: float, grow: float, threshold: float, window: int):
    self.bank, self.level, self.grow = bank, level, grow
    self.threshold, self.window = threshold, window
    self.started, self.results, self.members = 0, [], set()
    self.promotions: list[tuple[int, float | None]] = []

  def start(self, index: int, rng: np.random.Generator) -> TrialStart:
    if self.level is None:
      return TrialStart()
    choices = np.flatnonzero(self.bank["remaining"] <= self.level)
    k = choices[rng.integers(len(choices))]
    if self.started < self.window:
      self.started += 1
      self.members.add(index)
    return TrialStart(poses={"robot": self.bank["robot"][k], "ball": self.bank["ball"][k]})

  def record(self, index: int, success: bool, steps: int) -> None:
    if index not in self.members:
      return
    self.members.discard(index)
    self.results.append(success)
    if len(self.results) < self.window:
      return
    rate = float(np.mean(self.results))
    self.started, self.results, self.members = 0, [], set()
    if rate >= self.threshold:
      self.level = self.level * self.grow
      self.level = None if self.level > FULL_LEVEL else self.level
      self.promotions.append((steps, self.level))


def greedy_on_bank(q: np.ndarray, design, bank: dict, level: int, trials: int,
                   seed: int = 5) -> dict:
  """The greedy policy from the missions' starts with at most ``level`` steps left."""
  rng = np.random.default_rng([seed, level])
  chosen = iter(rng.choice(np.flatnonzero(bank["remaining"] <= level), trials).tolist())
  env = with_memory(BatchedVectorEnv("shoot", min(100, trials), seed=[seed, level, 1]), design)
  goals = []

  def next_trial(index):
    k = next(chosen, None)
    return None if k is None else TrialStart(poses={"robot": bank["robot"][k],
                                                    "ball": bank["ball"][k]})
  loop.TrialRunner(env, key="g", decide=lambda s, d, ids: q[d[ids]].argmax(axis=1),
                   next_trial=next_trial, on_trial_end=lambda i, o: goals.append(o.success),
                   max_hold_steps=holding.DEFAULT_MAX_HOLD_STEPS,
                   time_limit_steps=FULL_LEVEL).run()
  env.close()
  return output.rate(int(sum(goals)), trials)


def reach_from_random_starts(q: np.ndarray, design, trials: int) -> dict:
  """Greedy from random starts: the goals, and the trials in which the ball was
  ever seen and ever looked large (the robot got near it)."""
  env = with_memory(BatchedVectorEnv("shoot", min(100, trials), seed=[TEST_SEED, 9]), design)
  n = env.num_envs
  seen, large = np.zeros(n, bool), np.zeros(n, bool)
  rows = []
  counter = iter(range(trials))

  def next_trial(index):
    trial = next(counter, None)
    if trial is None:
      return None
    seen[index] = large[index] = False
    return TrialStart(seed=[TEST_SEED, trial])

  def on_step(batch: loop.StepBatch):
    ids = np.flatnonzero(batch.running)
    paper_states, _ = memory.reduce(batch.vector_step.states["g"][ids], design)
    visible, _, looks_large = memory.percept_flags(paper_states)
    seen[ids] |= visible
    large[ids] |= looks_large

  loop.TrialRunner(env, key="g", decide=lambda s, d, ids: q[d[ids]].argmax(axis=1),
                   next_trial=next_trial,
                   on_trial_end=lambda i, o: rows.append((o.success, seen[i], large[i])),
                   max_hold_steps=holding.DEFAULT_MAX_HOLD_STEPS, time_limit_steps=FULL_LEVEL,
                   on_step=on_step).run()
  env.close()
  goals, ever_seen, ever_large = (int(v) for v in np.sum(rows, axis=0))
  return dict(goals=output.rate(goals, trials), ball_ever_seen=output.rate(ever_seen, trials),
              ball_ever_large=output.rate(ever_large, trials))


def run(options) -> dict:
  work = pathlib.Path(options.work)
  work.mkdir(parents=True, exist_ok=True)
  bank_path = work / f"bank_{options.fit_trials}.npz"
  if bank_path.exists():
    with np.load(bank_path) as saved:
      bank = {k: saved[k] for k in saved.files}
  else:
    bank = orbit_bank(options.fit_trials)
    np.savez(bank_path, **bank)
  design = memory.get_design(options.design)
  args = config.TrainArgs(qg_steps=options.steps, qg_gamma=options.gamma,
                          train_time_limit_steps=options.train_time_limit_steps)
  seed = options.seed
  env = with_memory(BatchedVectorEnv("shoot", args.num_envs, seed=[seed, 11]), design)
  q = np.zeros((memory.space_size(memory.space_name("g", design)), design.n_actions))
  learner = factories.make_learner(args, "qg", q, np.random.default_rng([seed, 2]),
                                   num_envs=env.num_envs)
  act_rng, start_rng = np.random.default_rng([seed, 1]), np.random.default_rng([seed, 3])
  missions = OrbitMissions(bank, options.start_level, options.grow, options.threshold,
                           options.window)
  easy = Curriculum(args.mission_start)
  counts = dict(trials=0, goals=0)

  def next_trial(index):
    u = start_rng.random()
    if u < options.lem_mix:
      return TrialStart(mission_distance=easy.start(index, args))
    if u < options.lem_mix + options.random_mix:
      return TrialStart()
    return missions.start(index, start_rng)

  def on_trial_end(index, outcome):
    counts["trials"] += 1
    counts["goals"] += int(outcome.success)
    easy.record(index, outcome.success, args)
    missions.record(index, outcome.success, runner.total_steps)

  runner = loop.TrialRunner(
      env, key="g", decide=lambda s, decision, ids: learner.choose(decision[ids], act_rng, envs=ids),
      next_trial=next_trial, on_trial_end=on_trial_end, max_hold_steps=args.max_hold_steps,
      time_limit_steps=args.train_time_limit_steps, learner=learner,
      rewards=loop.REWARDS["shoot"])
  curve = []
  for point in (options.steps // 3, 2 * options.steps // 3, options.steps):
    runner.run(until_steps=point, budget=options.steps)
    test = test_q(design, learner.q, options.test_trials)
    curve.append(dict(step=point, random_starts=test, level=missions.level,
                      easy_mission_distance=easy.distance,
                      training_shoot_rate=round(100 * counts["goals"] / max(counts["trials"], 1), 1)))
    print(curve[-1], flush=True)
  env.close()
  np.save(work / "q.npy", learner.q)
  return dict(
      args=vars(options), bank=dict(decisions=int(len(bank["remaining"])),
                                    median_steps_left=float(np.median(bank["remaining"]))),
      promotions=missions.promotions, curve=curve,
      greedy_on_mission_starts={str(level): greedy_on_bank(learner.q, design, bank, level,
                                                           options.bank_trials)
                                for level in BANK_LEVELS},
      from_random_starts=reach_from_random_starts(learner.q, design, options.test_trials))


def main(argv=None) -> int:
  parser = output.parser("orbit_missions", __doc__)
  parser.add_argument("--work", default="runs/orbit_missions",
                      help="working folder: the orbit's bank of starts, the learned Q^g")
  parser.add_argument("--design", default="clock_near",
                      choices=[d for d in memory.DESIGNS if not memory.DESIGNS[d].action_bit],
                      help="memory design of the learned Q^g's state")
  parser.add_argument("--steps", type=int, default=1_500_000, help="control steps of learning")
  parser.add_argument("--gamma", type=float, default=0.999, help="discount per control step")
  parser.add_argument("--start-level", type=float, default=40.0,
                      help="first level: control steps left to the orbit's goal")
  parser.add_argument("--grow", type=float, default=1.5, help="level factor per promotion")
  parser.add_argument("--threshold", type=float, default=0.5, help="cohort rate that promotes")
  parser.add_argument("--window", type=int, default=40, help="trials per cohort")
  parser.add_argument("--random-mix", type=float, default=0.2,
                      help="share of training trials from random starts")
  parser.add_argument("--lem-mix", type=float, default=0.0,
                      help="share of training trials from the paper's easy missions")
  parser.add_argument("--train-time-limit-steps", type=int, default=400,
                      help="control steps per training trial")
  parser.add_argument("--fit-trials", type=int, default=512, help="orbit trials in the bank")
  parser.add_argument("--test-trials", type=int, default=300, help="random-start test trials")
  parser.add_argument("--bank-trials", type=int, default=200,
                      help="test trials per level from the missions' starts")
  parser.add_argument("--seed", type=int, default=0, help="seed of the learning and its tests")
  options = parser.parse_args(argv)
  if not (0 <= options.random_mix + options.lem_mix <= 1 and options.grow > 1
          and options.steps >= 3 and options.window >= 1):
    parser.error("--random-mix + --lem-mix must lie in [0, 1], --grow above 1, --steps >= 3 "
                 "and --window >= 1")
  output.write(options.out, run(options))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
