"""An imitable teacher: a privileged teacher trained with an imitation penalty
toward the table it teaches, and the tables read from it.

  python -m mjsoccer.studies.imitable_teacher --teacher RUN --seed 0 --design clock_near --work runs/imitable

A fixed teacher that reads the true poses turns where the camera has no cue,
so the table read from it in a design's S^g cannot do what it does
(docs/results/privileged_teacher.md). Here the teacher is made imitable by
the table (the family of A2D, Warrington et al. 2021, in its simplest form:
an imitation penalty on the teacher, as KL-regularised RL toward a prior
policy). Round k:

1. the table T_k is read from the teacher (`mjsoccer.deeprl.table_student`:
   cloned on the teacher's won trials, then DAgger rounds with the table
   driving and the teacher labelling every step), and tested as
   `mjsoccer.train` tests ``only_qg@<design>`` (Table 1's common trials);
2. the teacher is tested on the same trials (sampling, as it teaches);
3. the teacher learns on by PPO for ``--round-steps`` control steps in its
   own training setting, each decision that takes T_k's action in T_k's
   state earning ``--bonus`` more (`AdapterConfig.prior_table`): it keeps
   what shoots and gives up, where it costs little, what the table cannot
   copy.

The teacher reads the true poses in simulation only; every table reads the
camera's states alone. Each round's table is a Q^g file of
``<work>/round<k>`` that the real robot loads.
"""

from __future__ import annotations

import dataclasses
import pathlib
import time

from mjsoccer import cli
from mjsoccer import files
from mjsoccer.deeprl import agents
from mjsoccer.deeprl import evaluate
from mjsoccer.deeprl import learn
from mjsoccer.deeprl import table_student
from mjsoccer.deeprl.config import read_run_args
from mjsoccer.learners.decisions import with_design
from mjsoccer.perception import memory
from mjsoccer.run_folder import qtable_path
from mjsoccer.studies import output
from mjsoccer.studies.table_student import test_table

PROG = "python -m mjsoccer.studies.imitable_teacher"


def _teacher_rate(teacher_args, model_path, seed: int, trials: int) -> dict:
  """The teacher on the first ``trials`` common trials, sampling."""
  tested = dataclasses.replace(teacher_args, test_trials=trials, test_sampling=True)
  outcomes = evaluate.test_seed(tested, model_path, seed, None)
  return output.rate(sum(o["success"] for o in outcomes), len(outcomes))


def _learn_on(teacher_args, model, prior: pathlib.Path, design: str, bonus: float, steps: int,
              seed: int, round_index: int) -> None:
  """PPO on for ``steps`` control steps, agreeing with ``prior`` earning ``bonus``."""
  env = learn.make_train_env(teacher_args, design=design, prior_table=str(prior),
                             prior_bonus=bonus)
  env.seed(int(seed * 1000 + round_index))
  model.set_env(env)
  model._last_obs = None
  model.learn(total_timesteps=max(steps // teacher_args.action_repeat, 1),
              reset_num_timesteps=False, progress_bar=False)
  env.close()


def run(options) -> dict:
  teacher_args = read_run_args(options.teacher)
  if teacher_args.observation != "privileged":
    raise ValueError(f"--teacher {options.teacher}: a teacher reads the true poses "
                     f"(observation privileged); this run reads {teacher_args.observation}")
  import torch
  torch.set_num_threads(1)
  work = pathlib.Path(options.work)
  if (work / "rounds.json").exists():
    raise ValueError(f"--work {work} holds an earlier study (rounds.json); this study does "
                     "not resume: give a new --work")
  work.mkdir(parents=True, exist_ok=True)
  model_path = learn.model_path(options.teacher, options.seed)
  model = agents.load_model(teacher_args, model_path, env=None)
  rounds = []
  for index in range(options.rounds + 1):
    started = time.monotonic()
    q, fits = table_student.fit_table(teacher_args, model, options.design, seed=options.seed,
                                      fit_trials=options.fit_trials,
                                      dagger_rounds=options.dagger_rounds,
                                      dagger_trials=options.fit_trials)
    folder = work / f"round{index}"
    table = test_table(folder, q, options.design, options.seed, options.trials,
                       extra=dict(teacher_of=str(options.teacher), round=index,
                                  bonus=options.bonus))
    teacher = _teacher_rate(teacher_args, model_path, options.seed, options.trials)
    rounds.append(dict(round=index, table=table, teacher=teacher, fits=fits,
                       teacher_steps_after_start=index * options.round_steps,
                       wall_s=round(time.monotonic() - started, 1)))
    print(f"round {index}: teacher {teacher['rate']} %, its table "
          f"only_qg@{options.design} {table['rate']} %", flush=True)
    files.write_json_atomic(work / "rounds.json", rounds)
    if index == options.rounds:
      break
    prior = qtable_path(folder, with_design("qg", options.design), options.seed)
    _learn_on(teacher_args, model, prior, options.design, options.bonus, options.round_steps,
              options.seed, index)
    model_path = folder / "teacher.zip"
    model.save(model_path)
  return dict(teacher=str(options.teacher), seed=options.seed, design=options.design,
              bonus=options.bonus, round_steps=options.round_steps,
              fit_trials=options.fit_trials, dagger_rounds=options.dagger_rounds,
              trials=options.trials, rounds=rounds)


def main(argv=None) -> int:
  parser = cli.Parser(prog=PROG, description=__doc__.split("\n\n")[0])
  parser.add_argument("--teacher", required=True,
                      help="a deep-RL run folder of ppo on privileged (the teacher)")
  parser.add_argument("--seed", type=int, required=True, help="its training seed")
  parser.add_argument("--design", default="clock_near", choices=tuple(memory.DESIGNS),
                      help="the table's state design (default: %(default)s)")
  parser.add_argument("--rounds", type=int, default=4,
                      help="rounds of the teacher learning on toward its table (default: "
                           "%(default)s)")
  parser.add_argument("--round-steps", type=int, default=500_000,
                      help="the teacher's control steps per round (default: %(default)s)")
  parser.add_argument("--bonus", type=float, default=0.01,
                      help="reward per decision that agrees with the table (default: "
                           "%(default)s; a goal earns 1)")
  parser.add_argument("--fit-trials", type=int, default=512,
                      help="trials of each reading of the table (default: %(default)s)")
  parser.add_argument("--dagger-rounds", type=int, default=1,
                      help="DAgger rounds of each reading, the table driving (default: "
                           "%(default)s)")
  parser.add_argument("--trials", type=int, default=100, help="common test trials")
  parser.add_argument("--work", default="runs/imitable_teacher",
                      help="folder for the tables, teachers and results (default: %(default)s)")
  options = parser.parse_args(argv)
  if options.rounds < 0 or options.round_steps < 1 or options.fit_trials < 1:
    parser.error("--rounds must be >= 0, --round-steps and --fit-trials positive")
  result = run(options)
  output.write(options.work, result)
  print(f"{PROG}: " + ", ".join(f"round {r['round']}: teacher {r['teacher']['rate']} %, table "
                                f"{r['table']['rate']} %" for r in result["rounds"]))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
