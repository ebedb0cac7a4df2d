"""A taught design's jobs in ``python -m mjsoccer.train``: ``<design>+teacher``.

Where ``--states`` names ``clock_near+teacher`` (or ``paper+teacher``), that
design's Q^g is not learned by eq. 4 but taught, per seed, in three jobs of
the run's own folder:

1. ``teacher`` (``<out>/taught/teacher``, a `mjsoccer.deeprl` run folder): PPO
   on the true poses of robot and ball and the goal's (`tasks.privileged`), in
   shoot from random starts, each action repeated 4 control steps, its reward
   shaped by the potential ``behind_ball`` of the true poses, ten epochs per
   rollout (docs/results/privileged_teacher.md: 75 % from random starts,
   sampling, at 3M control steps). No hand-written controller is part of it.
2. ``student`` (``<out>/taught/student``): a recurrent agent on the camera's
   features alone, DAgger from the teacher for ``student_dagger_steps``, then
   PPO with the privileged critic and the same shaping.
3. ``qg@<design>+teacher``: the student read through the design's S^g
   (`mjsoccer.deeprl.table_student`): cloned on its won trials, then
   ``student_table_rounds`` DAgger rounds with the table driving; the last
   round's table is the Q^g file, which the coordination methods combine, the
   tests test and the real robot loads as any Q^g.

The teacher's row, ``teacher``, tests each seed's teacher on the run's common
trials, sampling its actions as it learned and as it taught (each trial
from a generator of its own). It reads the true poses: a reference, never a
policy of the robot. The teacher's and the student's control steps count in
the taught Q^g's training cost.
"""

from __future__ import annotations

import pathlib
import time

import numpy as np

from mjsoccer import files
from mjsoccer import run_folder
from mjsoccer.deeprl import agents
from mjsoccer.deeprl import evaluate
from mjsoccer.deeprl import learn
from mjsoccer.deeprl import table_student
from mjsoccer.deeprl.config import DeepArgs
from mjsoccer.learners.decisions import split_job
from mjsoccer.perception import memory
from mjsoccer.training.config import TEACHER_ROW
from mjsoccer.training.config import TrainArgs
from mjsoccer.training.jobs import TAUGHT_AGENTS

_SHARED = dict(task="shoot", shaping="behind_ball", action_repeat=4, train_time_limit_steps=1000,
               curriculum=False, n_epochs=10, batch_size=512, checkpoint_steps=250_000)
"""What the teacher and the student share: the setting measured in
docs/results/privileged_teacher.md ("A smaller budget")."""


def agent_args(args: TrainArgs, agent: str) -> DeepArgs:
  """The deep-RL arguments of a taught design's ``agent`` in run ``args``."""
  folder = run_folder.taught_run_dir(args.out, agent)
  tests = dict(seeds=args.seeds, test_trials=args.eval_trials, eval_seed=args.eval_seed,
               easy_eval_distance=args.easy_eval_distance, time_limit_steps=args.time_limit_steps,
               max_hold_steps=args.max_hold_steps, greedy_trials=args.greedy_trials,
               n_bootstrap=args.n_bootstrap, num_envs=min(64, args.num_envs))
  if agent == "teacher":
    return DeepArgs(out=str(folder), algo="ppo", observation="privileged", hidden=(256, 256),
                    steps=args.teacher_steps, test_sampling=True, **tests, **_SHARED)
  if agent == "student":
    return DeepArgs(out=str(folder), algo="recurrent_ppo", observation="features",
                    critic="privileged", teacher=str(run_folder.taught_run_dir(args.out,
                                                                               "teacher")),
                    dagger_steps=args.student_dagger_steps, steps=args.student_steps,
                    **tests, **_SHARED)
  raise ValueError(f"unknown taught agent {agent!r}; one of: {', '.join(TAUGHT_AGENTS)}")


def _agent_folder(args: TrainArgs, agent: str) -> tuple[DeepArgs, pathlib.Path]:
  """``agent``'s arguments and run folder, made (args.json) or checked."""
  deep = agent_args(args, agent)
  folder = pathlib.Path(deep.out)
  path = folder / "args.json"
  if path.exists():
    if files.read_json(path) != deep.to_json():
      raise ValueError(f"{path} holds a {agent} of other arguments; it belongs to this run "
                       "and is written by it alone: use a new --out")
  else:
    folder.mkdir(parents=True, exist_ok=True)
    files.write_json_atomic(path, deep.to_json())
  return deep, folder


def train_agent(args: TrainArgs, agent: str, seed: int, progress=None) -> None:
  """Trains ``agent`` ("teacher" or "student") of ``seed``, resuming."""
  deep, folder = _agent_folder(args, agent)
  learn.train_seed(deep, folder, seed, progress=None if progress is None else (
      lambda seed, state: progress(state["control_steps"], _figures(state))))


def _figures(state: dict) -> dict:
  last = state["curve"][-1] if state["curve"] else {}
  figures = {}
  if last.get("shoot_rate") is not None:
    figures["train%"] = round(last["shoot_rate"], 1)
  if last.get("greedy_shoot_rate") is not None:
    figures["greedy%"] = round(last["greedy_shoot_rate"], 1)
  return figures


def _agent_record(folder: pathlib.Path, seed: int) -> dict:
  return files.read_json(learn.seed_dir(folder, seed) / "done.json")


def fit_student_table(args: TrainArgs, name: str, seed: int, progress=None) -> None:
  """Table job ``qg@<design>+teacher`` of ``seed``: the student read through the
  design's S^g (module doc), saved as that Q^g; one piece (a rerun repeats it)."""
  _, variant = split_job(name)
  design = memory.get_design(variant).name
  started = time.monotonic()
  student, folder = _agent_folder(args, "student")
  model = agents.load_model(student, learn.model_path(folder, seed), env=None)
  q, rounds = table_student.fit_table(student, model, design, seed=seed,
                                      fit_trials=args.student_table_trials,
                                      dagger_rounds=args.student_table_rounds,
                                      dagger_trials=args.student_table_trials)
  fit_steps = sum(r["steps"] for r in rounds)
  teacher = _agent_record(run_folder.taught_run_dir(args.out, "teacher"), seed)
  taught = _agent_record(folder, seed)
  table_student.save_q(args, name, seed, q, extra=dict(
      taught_by=TEACHER_ROW, rounds=rounds, teacher_steps=teacher["control_steps"],
      student_steps=taught["control_steps"], fit_steps=fit_steps))
  curve = files.read_json(learn.seed_dir(folder, seed) / "progress.json")["curve"]
  files.write_json_atomic(run_folder.curve_path(args.out, name, seed), [
      dict(point, step=point["control_steps"], trials=point.get("episodes"))
      for point in curve if point.get("phase") != "dagger" or "greedy_shoot_rate" in point])
  fit_s = time.monotonic() - started
  files.write_json_atomic(run_folder.done_path(args.out, name, seed), dict(
      steps=teacher["control_steps"] + taught["control_steps"] + fit_steps,
      trials=sum(r["trials"] for r in rounds), faults=0,
      wall_s=teacher["wall_s"] + taught["wall_s"] + fit_s,
      parts=dict(teacher=dict(steps=teacher["control_steps"], wall_s=teacher["wall_s"]),
                 student=dict(steps=taught["control_steps"], wall_s=taught["wall_s"]),
                 table=dict(steps=fit_steps, wall_s=round(fit_s, 1), rounds=rounds))))
  if progress is not None:
    progress(fit_steps, {"rounds": len(rounds)})


def test_teacher(args: TrainArgs, seed: int, test: str, progress=None) -> None:
  """The ``teacher`` row of ``seed`` on the run's common trials of ``test``."""
  from mjsoccer.training import evaluation
  path = run_folder.eval_path(args.out, TEACHER_ROW, seed, test)
  if path.exists():
    return
  teacher, folder = _agent_folder(args, "teacher")
  outcomes = evaluate.test_seed(teacher, learn.model_path(folder, seed), seed,
                                evaluation.test_distance(args, test))
  files.write_json_atomic(path, outcomes)
  if progress is not None:
    progress(sum(o["steps"] for o in outcomes), {"shoot%": round(
        100.0 * float(np.mean([o["success"] for o in outcomes])), 1)})


def run_job(args: TrainArgs, kind: str, name: str, seed: int, test: str, progress=None) -> None:
  """A taught design's job for `mjsoccer.training.scheduler` (its ``taught_runner``)."""
  import torch
  torch.set_num_threads(1)  # One worker per core.
  if kind == "taught":
    train_agent(args, name, seed, progress)
  elif kind == "table":
    fit_student_table(args, name, seed, progress)
  elif kind == "eval" and name == TEACHER_ROW:
    test_teacher(args, seed, test, progress)
  else:
    raise ValueError(f"{kind} job {name!r} is not a taught design's")
