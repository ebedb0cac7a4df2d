"""A Q-table student of a camera-only deep student, tested as the run's Q^g is.

  python -m mjsoccer.studies.table_student --run RUN --seed 1 --design clock_near --work runs/table_student

Fits the table (`mjsoccer.deeprl.table_student`: the deep student of
``--run``'s seed cloned on its won trials, then DAgger rounds with the table
driving) and tests each round's table as `mjsoccer.train` tests
``only_qg@<design>``: Table 1's common trials in shoot_avoid against the
paper's enemy, from random starts, greedy (eq. 5) with the run's holds
(`mjsoccer.training.evaluation.evaluate`). Each round's table is a Q^g file
of a run folder ``<work>/round<k>`` (``qtables/qg@<design>_seed<k>.npz``),
so the real robot and the coordination methods load it as any Q^g. Beside
them, the deep student's own test on the same trials.
"""

from __future__ import annotations

import pathlib
import time

from mjsoccer import cli
from mjsoccer import files
from mjsoccer import run_folder
from mjsoccer.deeprl import agents
from mjsoccer.deeprl import learn
from mjsoccer.deeprl import table_student
from mjsoccer.deeprl.config import read_run_args
from mjsoccer.learners import holding
from mjsoccer.learners.decisions import with_design
from mjsoccer.perception import memory
from mjsoccer.studies import output
from mjsoccer.training import evaluation
from mjsoccer.training.config import TrainArgs

PROG = "python -m mjsoccer.studies.table_student"


def test_table(work: pathlib.Path, q, design: str, seed: int, trials: int, extra: dict,
               max_hold_steps: int = holding.DEFAULT_MAX_HOLD_STEPS) -> dict:
  """``q`` saved as run ``work``'s Q^g of ``design`` and ``seed``, tested as
  `mjsoccer.train` tests only_qg on it (with its hold cap): the rate and its
  interval."""
  args = TrainArgs(out=str(work), seeds=(seed,), eval_trials=trials,
                   max_hold_steps=max_hold_steps)
  table_student.save_q(args, with_design("qg", design), seed, q, extra)
  method = with_design("only_qg", design)
  evaluation.evaluate(args, method, seed)
  outcomes = files.read_json(run_folder.eval_path(args.out, method, seed))
  return output.rate(sum(o["success"] for o in outcomes), len(outcomes))


def run(options) -> dict:
  args = read_run_args(options.run)
  model = agents.load_model(args, learn.model_path(options.run, options.seed), env=None)
  work = pathlib.Path(options.work)
  rounds_tested = []

  def on_round(index, q):
    started = time.monotonic()
    found = test_table(work / f"round{index}", q, options.design, options.seed, options.trials,
                       extra=dict(student_of=str(options.run), round=index),
                       max_hold_steps=options.max_hold_steps)
    rounds_tested.append(dict(round=index, only_qg=found,
                              test_s=round(time.monotonic() - started, 1)))
    print(f"round {index}: only_qg@{options.design} {found['rate']} %", flush=True)

  started = time.monotonic()
  _, fits = table_student.fit_table(args, model, options.design, seed=options.seed,
                                    fit_trials=options.fit_trials,
                                    dagger_rounds=options.dagger_rounds,
                                    dagger_trials=options.dagger_trials, on_round=on_round)
  deep = files.read_json(run_folder.deeprl_test_path(options.run, "main", options.seed))
  deep = deep[:options.trials]
  return dict(run=str(options.run), seed=options.seed, design=options.design,
              fit_trials=options.fit_trials, dagger_rounds=options.dagger_rounds,
              dagger_trials=options.dagger_trials, max_hold_steps=options.max_hold_steps,
              deep_student=output.rate(sum(o["success"] for o in deep), len(deep)),
              rounds=[dict(fit, **tested) for fit, tested in zip(fits, rounds_tested)],
              wall_s=round(time.monotonic() - started, 1))


def main(argv=None) -> int:
  parser = cli.Parser(prog=PROG, description=__doc__.split("\n\n")[0])
  parser.add_argument("--run", required=True, help="a deep-RL run folder of a camera student")
  parser.add_argument("--seed", type=int, required=True, help="its training seed")
  parser.add_argument("--design", default="clock_near", choices=tuple(memory.DESIGNS),
                      help="the table's state design (default: %(default)s)")
  parser.add_argument("--fit-trials", type=int, default=512,
                      help="trials the deep student drives (its won ones count)")
  parser.add_argument("--dagger-rounds", type=int, default=2, help="rounds the table drives")
  parser.add_argument("--dagger-trials", type=int, default=512, help="trials per DAgger round")
  parser.add_argument("--trials", type=int, default=100, help="common test trials")
  parser.add_argument("--max-hold-steps", type=int, default=holding.DEFAULT_MAX_HOLD_STEPS,
                      help="the hold cap of the table's test and of its file, which the "
                           "real robot holds by (default: the run's, %(default)s)")
  parser.add_argument("--work", default="runs/table_student",
                      help="folder for the tables and their tests (default: %(default)s)")
  parser.add_argument("--out", default="", help="where results.json goes (default: --work)")
  options = parser.parse_args(argv)
  result = run(options)
  output.write(options.out or options.work, result)
  print(f"only_qg@{options.design}: " + ", ".join(
      f"round {r['round']} {r['only_qg']['rate']} %" for r in result["rounds"])
        + f"; the deep student {result['deep_student']['rate']} %")
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
