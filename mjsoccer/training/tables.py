"""`train_table`: learns one Q-table (or a modular learner's tables) as a
resumable function of (args, name, seed).

Q^g in shoot (with easy missions), Q^r in avoid, or Q^c for `learn` /
`scratch` in shoot_avoid; or the tables of a modular learner in shoot_avoid
(`w_learning`'s W^g and W^r, `gm_sarsa`'s relearned Q^g and Q^r:
`mjsoccer.learners.modular`). It checkpoints every `checkpoint_interval`
steps at a trial boundary; a rerun resumes from the last checkpoint and,
because every generator's state is saved with it, reaches the same table bit
for bit.
"""

from __future__ import annotations

import math
import time

import numpy as np

from mjsoccer import files
from mjsoccer import run_folder
from mjsoccer.learners import coordination
from mjsoccer.learners import qtable_io
from mjsoccer.learners.decisions import split_job
from mjsoccer.learners.decisions import with_design
from mjsoccer.perception import memory
from mjsoccer.rollout import greedy
from mjsoccer.rollout import loop
from mjsoccer.run_folder import done_path
from mjsoccer.run_folder import qtable_path
from mjsoccer.tasks import memory_env
from mjsoccer.tasks import vector
from mjsoccer.training import agents
from mjsoccer.training import curve_bins
from mjsoccer.training.config import TrainArgs
from mjsoccer.training.curriculum import Curriculum
from mjsoccer.training.factories import _budget
from mjsoccer.training.factories import _hyperparameters
from mjsoccer.training.factories import _initial_table
from mjsoccer.training.factories import batched_env_for
from mjsoccer.training.factories import make_learner
from mjsoccer.training.factories import make_modular_learner
from mjsoccer.training.factories import make_train_env
from mjsoccer.training.jobs import _JOB_SALT
from mjsoccer.training.jobs import MODULAR_JOBS
from mjsoccer.training.jobs import TABLE_JOBS
from mjsoccer.training.jobs import Progress
from mjsoccer.training.jobs import TableJob

CHECKPOINT_META = "checkpoint_meta"
"""The npz entry that holds a checkpoint's figures (JSON text), beside its arrays."""


def train_table(args: TrainArgs, name: str, seed: int, progress: Progress | None = None) -> None:
  """Learns table `name` for `seed`, resuming from its last checkpoint."""
  base, design = split_job(name)
  job = TABLE_JOBS[base]
  if base == "qr" and design != memory.PAPER:
    raise ValueError(f"table job {name!r}: Q^r learns on S^r, which takes no memory; "
                     "every design shares 'qr'")
  phase = run_folder.phase_dir(args.out, name, seed)
  if done_path(args.out, name, seed).exists():
    return
  with_modules = base in MODULAR_JOBS
  budget = _budget(args, base)
  started = time.monotonic()
  # A design's table learns from the same seeds as the paper's: paired runs.
  env = make_train_env(args, job.task, [seed, _JOB_SALT[base]], seed, design)
  rng = np.random.default_rng([seed, _JOB_SALT[base], 1])
  replay_rng = np.random.default_rng([seed, _JOB_SALT[base], 2])
  checkpoint = phase / "checkpoint.npz"
  if checkpoint.exists():
    saved = np.load(checkpoint, allow_pickle=False)
    # The checkpoint's figures lie in its one atomic file; checkpoint.json, written
    # after it, may be the previous checkpoint's if a kill fell between the two.
    meta = files.read_json_entry(saved, CHECKPOINT_META, phase / "checkpoint.json")
    q = None if with_modules else np.array(saved["q"])
    trials, curves = meta["trials"], meta["curves"]
    faults = meta.get("faults", 0)
    bins_state = meta.get("curve_bins")  # None in a checkpoint of an older version.
    rates_state = meta.get("step_rates")
    curriculum = Curriculum(**meta["curriculum"])
    started -= meta.get("wall_s", 0.0)  # The invocations before this one.
  else:
    saved = meta = None
    q = None if with_modules else _initial_table(args, name, seed)
    trials = faults = 0
    curves, bins_state, rates_state = [], None, None
    with_missions = base == "qg" or (args.coord_missions and job.task == "shoot_avoid")
    curriculum = Curriculum(args.mission_start if with_missions else None)
  if with_modules:
    learner = make_modular_learner(args, base, seed, env.num_envs, design)
  else:
    learner = make_learner(args, base, q, replay_rng, num_envs=env.num_envs)

  interval = curve_bins.curve_interval(args.curve_interval, budget)
  bins = curve_bins.StartBins(interval, env.num_envs, bins_state)
  # Collisions per step by the interval each step falls in; shoot rates by trial start.
  rates = curve_bins.StepRates(interval, rates_state) if job.task != "shoot" else None

  def on_step(batch):
    stepped = int(batch.running.sum())
    rates.add(runner.total_steps - stepped, stepped,
              int((batch.vector_step.collision & batch.running).sum()))

  def next_trial(index):
    distance = curriculum.start(index, args)
    bins.start(index, runner.total_steps, distance)
    return vector.TrialStart(seed=None, mission_distance=distance)

  def on_trial_end(index, outcome):
    nonlocal trials, faults
    trials += 1
    if outcome.fault:  # The physics failed: the trial says nothing of the robot.
      faults += 1
      bins.abandon(index, cut=False)
      return
    curriculum.record(index, outcome.success, args)
    if outcome.cut_by_budget:
      bins.abandon(index)  # Cut by the budget's end: no outcome of its own.
    else:
      bins.end(index, outcome)

  runner = loop.TrialRunner(
      env, key=job.space, decide=lambda states, decision, ids: learner.choose(decision[ids], rng, envs=ids),
      next_trial=next_trial, on_trial_end=on_trial_end, max_hold_steps=args.max_hold_steps,
      time_limit_steps=args.train_time_limit_steps, learner=learner,
      rewards=loop.REWARDS[job.rewards], on_step=None if rates is None else on_step,
      collision_cost=args.collision_cost)
  if saved is not None:
    runner.restore(saved)
    env.set_state({k[len("env_"):]: saved[k] for k in saved.files if k.startswith("env_")},
                  meta["env"])
    rng.bit_generator.state = meta["agent_rng"]
    replay_rng.bit_generator.state = meta["replay_rng"]
    _restore_learner(learner, saved, meta)
  next_checkpoint = (runner.total_steps // args.checkpoint_interval + 1) * args.checkpoint_interval
  next_curve = (runner.total_steps // interval + 1) * interval
  with_greedy = args.greedy_trials > 0 and job.name in args.greedy_tables
  next_greedy = ((runner.total_steps // args.greedy_interval + 1) * args.greedy_interval
                 if with_greedy else math.inf)
  greedy_env = _greedy_env(args, job, seed, design) if with_greedy else None
  done = False
  while not done:
    done = runner.run(until_steps=min(next_checkpoint, next_curve, next_greedy), budget=budget)
    steps = runner.total_steps
    if with_greedy and (steps >= next_greedy or done):
      curves.append(_greedy_point(args, job, greedy_env, learner.q, steps, trials))
      next_greedy = (steps // args.greedy_interval + 1) * args.greedy_interval
    if steps >= next_curve or done:
      if job.task != "avoid":
        curves += bins.points(steps, shoot=True, avoid=False, final=done)
      if rates is not None:
        curves += rates.points(steps, final=done)
    next_curve = (steps // interval + 1) * interval
    if progress is not None:
      progress(min(steps, budget), _live_figures(curves, curriculum, faults))
    if steps >= next_checkpoint and not done:
      env_arrays, env_values = env.get_state()
      meta = dict(
          steps=steps, trials=trials, faults=faults, curves=curves, curve_bins=bins.state(),
          step_rates=None if rates is None else rates.state(),
          curriculum=curriculum.state(),
          env=env_values, agent_rng=rng.bit_generator.state,
          decisions_since_planning=getattr(learner, "decisions_since_planning", 0),
          replay_rng=replay_rng.bit_generator.state, wall_s=time.monotonic() - started)
      files.write_npz_atomic(checkpoint, **_learner_arrays(learner), **runner.arrays(),
                             **{f"env_{k}": v for k, v in env_arrays.items()},
                             **{CHECKPOINT_META: files.json_entry(meta)})
      files.write_json_atomic(phase / "checkpoint.json", meta)  # For people; resume reads the npz.
      next_checkpoint = (steps // args.checkpoint_interval + 1) * args.checkpoint_interval
  qtable_path(args.out, name, seed).parent.mkdir(parents=True, exist_ok=True)
  learned = ({f"{base}_{k}": v for k, v in learner.tables().items()} if with_modules
             else {base: learner.q})
  for table_name, values in learned.items():
    table = coordination.table_spec(table_name)
    qtable_io.save_qtable(qtable_path(args.out, with_design(table_name, design), seed), values,
                          space=memory.space_name(table.space, design),
                          kind=table.kind,
                          hyperparameters=_hyperparameters(args, base), seed=seed,
                          extra=dict(trials=trials, steps=runner.total_steps,
                                     final_mission_distance=curriculum.distance),
                          visits=None if with_modules else learner.visits)
  files.write_json_atomic(run_folder.curve_path(args.out, name, seed), curves)
  files.write_json_atomic(done_path(args.out, name, seed), dict(
      steps=runner.total_steps, trials=trials, faults=faults, wall_s=time.monotonic() - started))
  env.close()


def _learner_arrays(learner) -> dict[str, np.ndarray]:
  """What a checkpoint keeps of the learner: its tables and any replay,
  model or traces (a modular learner's own `arrays`, prefixed "learner_")."""
  if not isinstance(learner, agents.TabularLearner):
    return {f"learner_{k}": v for k, v in learner.arrays().items()}
  arrays = {"q": learner.q}
  arrays |= {"visits": learner.visits} if learner.visits is not None else {}
  arrays |= learner.replay.arrays() if learner.replay is not None else {}
  arrays |= learner.model.arrays() if learner.model is not None else {}
  return arrays | (learner.traces.arrays() if learner.traces is not None else {})


def _restore_learner(learner, saved, meta: dict) -> None:
  """The inverse of `_learner_arrays` (with the checkpoint's JSON ``meta``)."""
  if not isinstance(learner, agents.TabularLearner):
    learner.restore({k[len("learner_"):]: saved[k] for k in saved.files
                     if k.startswith("learner_")})
    return
  if learner.visits is not None and "visits" in saved.files:
    learner.visits[:] = saved["visits"]
  if learner.replay is not None:
    learner.replay.restore(saved)
  if learner.model is not None:
    learner.model.restore(saved)
    learner.decisions_since_planning = meta["decisions_since_planning"]
  if learner.traces is not None:
    learner.traces.restore(saved)


GREEDY_SEED_OFFSET = 1
"""Greedy curves test on placements seeded eval_seed + this: held out from the test's."""


def _greedy_env(args: TrainArgs, job: TableJob, seed: int,
                design: str = memory.PAPER) -> vector.VectorEnv:
  """The batched simulator that greedy curves of ``seed``'s table are tested in."""
  return memory_env.with_memory(
      batched_env_for(args, job.task, min(args.num_envs, args.greedy_trials), 0, seed), design)


def _greedy_point(args: TrainArgs, job: TableJob, env: vector.VectorEnv, q: np.ndarray,
                  steps: int, trials: int) -> dict:
  """A learning-curve point: the greedy policy of ``q`` from random starts, and
  from easy missions at the easy test's distance (``greedy_easy_shoot_rate``).

  Every trial starts from its own seed, so the point depends on ``q`` only,
  not on what ``env`` ran before.
  """
  def run(distance):
    return greedy.run_greedy(env, q.copy(), key=job.space, trials=args.greedy_trials,
                             seed=args.eval_seed + GREEDY_SEED_OFFSET,
                             max_hold_steps=args.max_hold_steps,
                             time_limit_steps=args.time_limit_steps, mission_distance=distance)

  result = run(None)
  collisions = sum(o.collisions for o in result.outcomes)
  total = sum(o.steps for o in result.outcomes)
  point = dict(step=steps, episodes=trials, greedy_shoot_rate=result.shoot_rate,
               greedy_collisions_per_step=collisions / total if job.task == "shoot_avoid" else None,
               greedy_steps_to_shoot=result.steps_to_shoot)
  if args.easy_eval_distance is not None:
    point["greedy_easy_shoot_rate"] = run(args.easy_eval_distance).shoot_rate
  return point


def _live_figures(curves, curriculum, faults: int = 0) -> dict:
  figures = {"faults": faults} if faults else {}
  shooting = [p for p in curves if p.get("shoot_rate") is not None]
  colliding = [p for p in curves if p.get("collisions_per_step") is not None]
  tests = [p for p in curves if "greedy_shoot_rate" in p]
  if shooting:
    figures["shoot%"] = round(shooting[-1]["shoot_rate"], 1)
  if colliding:
    figures["coll/step"] = round(colliding[-1]["collisions_per_step"], 4)
  if tests:
    figures["greedy%"] = round(tests[-1]["greedy_shoot_rate"], 1)
  if curriculum.distance is not None:
    figures["mission_m"] = round(curriculum.distance, 2)
  return figures
