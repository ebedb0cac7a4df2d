"""Where a camera-only student loses its teacher's shots, on the same trials.

  python -m mjsoccer.studies.student_gap --teacher RUN --student RUN --seed 1

Both runs are `mjsoccer.deeprl` runs: the teacher on the true poses, the
student on its camera (with ``--teacher``). On Table 1's common trials from
random starts (shoot_avoid, the enemy ignored as only_qg ignores it), each
decision is read by both, whoever drives:

* ``teacher_drives``: the teacher drives; its shoot rate, and on its own states how
  often the student's most probable action is the teacher's and the mean
  KL(teacher || student) (the student's memory runs along, as it would);
* ``student_drives``: the student drives; the same measures on the student's own
  states.

Both act as their runs' tests act (sampling with ``--test-sampling``, else
their most probable action). A student that agrees with its teacher on the
teacher's states and not on its own has the distribution shift DAgger is
for; one that disagrees on both cannot tell from its camera what the teacher
acts on, or has not learned it.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib

import numpy as np

from mjsoccer import cli
from mjsoccer import files
from mjsoccer.adapters.config import AdapterConfig
from mjsoccer.adapters.gym_vector import PRIVILEGED_FIELDS
from mjsoccer.adapters.gym_vector import make_inner_env
from mjsoccer.adapters.gym_vector import observe
from mjsoccer.deeprl import agents
from mjsoccer.deeprl import asymmetric
from mjsoccer.deeprl import dagger
from mjsoccer.deeprl import evaluate
from mjsoccer.deeprl import learn
from mjsoccer.deeprl.config import DeepArgs
from mjsoccer.deeprl.config import read_run_args
from mjsoccer.rollout import greedy
from mjsoccer.studies import output
from mjsoccer.training import evaluation

DRIVERS = ("teacher", "student")


def measure(teacher_run: str, student_run: str, seed: int, trials: int) -> dict:
  """The study's figures for training seed ``seed`` (module doc)."""
  teacher_args, student_args = read_run_args(teacher_run), read_run_args(student_run)
  if not student_args.teacher or student_args.critic != "privileged":
    raise ValueError(f"{student_run!r} is not a student of a teacher (no --teacher)")
  if student_args.action_repeat != teacher_args.action_repeat:
    raise ValueError("teacher and student repeat their actions differently; the study reads "
                     "both at each decision")
  teacher = agents.load_model(teacher_args, learn.model_path(teacher_run, seed), env=None)
  student = agents.load_model(student_args, learn.model_path(student_run, seed), env=None)
  config = dataclasses.replace(evaluate.test_config(student_args, trials), with_privileged=True)
  own = agents.actor_inputs(student_args)
  out = {}
  for driver in DRIVERS:
    env = make_inner_env(config, seed=[student_args.eval_seed, seed, evaluation.TIE_SALT])
    sampled = (teacher_args if driver == "teacher" else student_args).test_sampling
    out[f"{driver}_drives"] = _drive(driver, teacher, student, config, env, own, student_args, trials,
                         sampled)
    env.close()
  return out


def _drive(driver, teacher, student_model, config: AdapterConfig, env, own: int,
           args: DeepArgs, trials: int, sampled: bool) -> dict:
  student = dagger.Student(student_model, env.num_envs)
  fresh = np.ones(env.num_envs, np.float32)
  draws = [None] * env.num_envs
  repeat = evaluate.Repeats(env.num_envs, args.action_repeat)
  agree, divergence = [], []

  def on_start(index, trial):
    fresh[index] = 1.0
    repeat.restart(index)
    draws[index] = np.random.default_rng([args.eval_seed, trial, evaluate.SAMPLING_SALT])

  def choose(ids):
    obs = observe(config, env)[ids]
    taught = dagger._probabilities(teacher, obs[:, own:])
    learned = student.probabilities(
        asymmetric.student_observations(obs[:, :own], PRIVILEGED_FIELDS), fresh[ids], ids)
    fresh[ids] = 0.0
    agree.extend((taught.argmax(1) == learned.argmax(1)).tolist())
    divergence.extend((taught * (np.log(np.clip(taught, 1e-12, 1))
                                 - np.log(np.clip(learned, 1e-12, 1)))).sum(1).tolist())
    probabilities = taught if driver == "teacher" else learned
    if not sampled:
      return probabilities.argmax(axis=1).astype(np.int64)
    return evaluate.sample_actions(probabilities,
                                   np.array([draws[i].random() for i in ids.tolist()]))

  outcomes = greedy.run_common_trials(
      env, key=config.key, decide=lambda states, decision, ids: repeat.actions(ids, choose),
      trials=trials, seed=args.eval_seed, max_hold_steps=1,
      time_limit_steps=args.time_limit_steps, on_start=on_start)
  goals = sum(o.success for o in outcomes)
  return dict(shoot_rate=100.0 * goals / trials, shoot_rate_ci=output.rate(goals, trials)["ci95"],
              agreement=float(np.mean(agree)), kl_teacher_student=float(np.mean(divergence)),
              decisions=len(agree))


def main(argv=None) -> None:
  parser = cli.Parser(prog="python -m mjsoccer.studies.student_gap",
                      description=__doc__.split("\n\n")[0])
  parser.add_argument("--teacher", required=True, help="the teacher's deep-RL run folder")
  parser.add_argument("--student", required=True, help="the student's deep-RL run folder")
  parser.add_argument("--seed", type=int, default=0, help="the training seed of both")
  parser.add_argument("--trials", type=int, default=100, help="common trials from random starts")
  parser.add_argument("--out", default="", help="a JSON file to write (default: print only)")
  args = parser.parse_args(argv)
  try:
    found = measure(args.teacher, args.student, args.seed, args.trials)
  except ValueError as error:
    parser.error(str(error))
  text = json.dumps(dict(teacher=args.teacher, student=args.student, seed=args.seed,
                         trials=args.trials, **found), indent=1)
  if args.out:
    files.write_json_atomic(pathlib.Path(args.out), json.loads(text))
  print(text)


if __name__ == "__main__":
  main()
