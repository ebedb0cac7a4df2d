"""A Q-table student: a camera-only deep student read through a state design.

A deep student (a `mjsoccer.deeprl` run on the camera's features, by DAgger
and RL with the privileged critic) acts on what its camera can explain, so
its actions, unlike its teacher's, can be counted in the camera's quantised
states. Read through a state design's S^g (``clock_near``, or the paper's) it
becomes a Q^g like any other, as the orbit policy becomes one in
`mjsoccer.baselines.memory_proxy`:

* round 0, cloning: the deep student drives ``fit_trials`` training trials
  from random starts in its training task; every control step of its won
  trials counts its action in the design's state it was taken in;
* rounds 1..``dagger_rounds`` (DAgger, Ross et al. 2011): the table of the
  counts so far drives, holding each action until its state changes as a
  greedy Q^g does (a deterministic table that decides again in the same
  state repeats its action, so it acts on the state of each control step,
  whatever the hold cap); the deep student runs along on the same images,
  its memory its own, and every control step counts its action in the
  table's state. Counts add up over the rounds.

The table takes each state's most counted action (states never counted: the
hand-written memoryless table's, `memory_proxy.proxy_table`), written as a
Q^g of 1 at its action and 0 elsewhere (`memory_proxy.proxy_q`). The deep
student acts on its most probable action, as its tests do, at its run's
cadence (each action repeated ``action_repeat`` control steps, or, with
``hold``, held until the paper's S^g changes or the cap); nothing here
reads the true poses. Trial i of round k is placed by
``[FIT_SEED, seed, k, i]``, apart from every test.
"""

from __future__ import annotations

import pathlib

import numpy as np

from mjsoccer import run_folder
from mjsoccer.adapters.config import AdapterConfig
from mjsoccer.adapters.gym_vector import make_inner_env
from mjsoccer.adapters.gym_vector import observe
from mjsoccer.baselines.memory_proxy import FIT_SEED
from mjsoccer.baselines.memory_proxy import proxy_q
from mjsoccer.baselines.memory_proxy import proxy_table
from mjsoccer.deeprl import dagger
from mjsoccer.deeprl.config import DeepArgs
from mjsoccer.learners import qtable_io
from mjsoccer.learners.decisions import split_job
from mjsoccer.paper import NUM_ACTIONS
from mjsoccer.perception import memory
from mjsoccer.rollout import loop
from mjsoccer.tasks.memory_env import with_memory
from mjsoccer.tasks.vector import TrialStart
from mjsoccer.training.config import TrainArgs

LABELLERS = ("features", "privileged")
"""What the agent a table is read from may observe: the camera's features (a
deep student), or the true poses (a teacher, `mjsoccer.studies.imitable_teacher`)."""


def fit_config(args: DeepArgs, trials: int) -> AdapterConfig:
  """The simulations the table is fitted in: the deep agent's training task
  and observation (``design``'s states are added by `fit_env`)."""
  if args.observation not in LABELLERS:
    raise ValueError(f"a table student reads a deep agent on the camera's features or the "
                     f"true poses; this run is {args.algo} on {args.observation}")
  return AdapterConfig(task=args.task, num_envs=min(64, trials), observation=args.observation,
                       time_limit_steps=args.train_time_limit_steps)


def fit_env(config: AdapterConfig, design: str, seed):
  """``config``'s simulations with ``design``'s S^g as their "g" states."""
  return with_memory(make_inner_env(config, seed=seed), design)


def count_actions(args: DeepArgs, model, design: str, *, trials: int, seed: int, round_index: int,
                  table: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
  """(states, actions) counts of deep student ``model``'s actions in
  ``design``'s S^g over ``trials`` trials, and their figures: the student
  drives and its won trials count (``table`` None), or ``table`` (an action
  per state) drives and every step counts (module doc)."""
  config = fit_config(args, trials)
  design_spec = memory.get_design(design)
  env = fit_env(config, design, [FIT_SEED, seed, round_index])
  n = env.num_envs
  student = dagger.Student(model, n)
  fresh = np.ones(n, np.float32)
  proposal = np.zeros(n, np.int64)  # The student's action at this step ...
  proposed_in = np.full(n, -1, np.int64)  # ... the paper S^g it was decided in ...
  proposal_age = np.zeros(n, np.int64)  # ... and how long it has lasted.
  steps: list[list] = [[] for _ in range(n)]
  counts = np.zeros((memory.space_size(memory.space_name(config.key, design)), NUM_ACTIONS))
  counter = iter(range(trials))
  goals: list[bool] = []
  driven = [0]  # Control steps of all trials.

  def next_trial(index):
    trial = next(counter, None)
    if trial is None:
      return None
    fresh[index] = 1.0
    proposed_in[index], proposal_age[index] = -1, 0
    steps[index] = []
    return TrialStart(seed=[FIT_SEED, seed, round_index, trial])

  def choose(ids):
    observations = observe(config, env)[ids]
    probabilities = student.probabilities(observations, fresh[ids], ids)
    fresh[ids] = 0.0
    return probabilities.argmax(axis=1)

  def decide(all_states, decision, ids):
    paper, _ = memory.reduce(decision[ids], design_spec)
    if args.hold:  # As it learned: a new action when its S^g changes, or at the cap.
      due = (paper != proposed_in[ids]) | (proposal_age[ids] >= args.max_hold_steps)
    else:  # Each action for args.action_repeat control steps.
      due = proposal_age[ids] % args.action_repeat == 0
    if due.any():
      proposal[ids[due]] = choose(ids[due])
      proposed_in[ids[due]] = paper[due]
      proposal_age[ids[due]] = 0
    proposal_age[ids] += 1
    return proposal[ids].copy() if table is None else table[decision[ids]]

  def on_step(batch: loop.StepBatch):
    for index in np.flatnonzero(batch.running).tolist():
      steps[index].append((int(batch.decision_state[index]), int(proposal[index])))

  def on_trial_end(index, outcome):
    goals.append(outcome.success)
    driven[0] += outcome.steps
    if table is not None or outcome.success:
      for state, action in steps[index]:
        counts[state, action] += 1

  loop.TrialRunner(env, key=config.key, decide=decide, next_trial=next_trial,
                   on_trial_end=on_trial_end, max_hold_steps=1,
                   time_limit_steps=config.time_limit_steps, on_step=on_step).run()
  env.close()
  return counts, dict(round=round_index, driver="student" if table is None else "table",
                      trials=trials, goals=int(sum(goals)), steps=driven[0],
                      states_counted=int((counts.sum(axis=1) > 0).sum()))


def fit_table(args: DeepArgs, model, design: str, *, seed: int, fit_trials: int,
              dagger_rounds: int, dagger_trials: int,
              on_round=None) -> tuple[np.ndarray, list]:
  """The table student of ``model`` on ``design`` (module doc): its Q^g, and
  each round's figures. ``on_round(round, q)`` hears each round's table."""
  design_spec = memory.get_design(design)
  if design_spec.action_bit:
    raise ValueError(f"design {design!r} sets a memory bit by its actions; a table student "
                     "takes the camera's 9 actions")
  counts, figures = count_actions(args, model, design, trials=fit_trials, seed=seed,
                                  round_index=0)
  rounds = [figures]
  table = proxy_table(design_spec, counts)
  if on_round is not None:
    on_round(0, proxy_q(table))
  for index in range(1, dagger_rounds + 1):
    more, figures = count_actions(args, model, design, trials=dagger_trials, seed=seed,
                                  round_index=index, table=table)
    counts += more
    rounds.append(figures)
    table = proxy_table(design_spec, counts)
    if on_round is not None:
      on_round(index, proxy_q(table))
  return proxy_q(table), rounds


def save_q(args: TrainArgs, name: str, seed: int, q: np.ndarray, extra: dict) -> pathlib.Path:
  """``q`` written as run ``args.out``'s Q^g ``name`` (``qg@<design>...``) of
  ``seed``, with the hold cap and image size the real robot reads from it."""
  path = run_folder.qtable_path(args.out, name, seed)
  path.parent.mkdir(parents=True, exist_ok=True)
  qtable_io.save_qtable(path, q, space=memory.space_name("g", split_job(name)[1]), seed=seed,
                        extra=extra,
                        hyperparameters=dict(max_hold_steps=args.max_hold_steps,
                                             image_size=[args.image_width, args.image_height]))
  return path
