"""python -m mjsoccer.deeprl: train and test one deep-RL agent into a run folder.

  python -m mjsoccer.deeprl --algo ppo --task shoot --observation features --steps 300000

For each seed it trains the agent (`mjsoccer.deeprl.learn`, resumable: rerun
the same command after an interruption) and tests it on Table 1's common
trials (`mjsoccer.deeprl.evaluate`), then writes results.json in
`mjsoccer.train`'s layout (the agent's row in ``methods``, the easy-mission
table in ``extra.tables``) and results.md. Needs the ``[deep]`` extra.
"""

from __future__ import annotations

import dataclasses
import pathlib
import sys

from mjsoccer import cli
from mjsoccer import files
from mjsoccer import wall_time
from mjsoccer.deeprl.config import DeepArgs
from mjsoccer.deeprl.config import check_deep_extra
from mjsoccer.training.config import parse_value

PROG = "python -m mjsoccer.deeprl"


def parse_args(argv=None) -> DeepArgs:
  args = cli.parse_preset_args(DeepArgs, None, parse_value, prog=PROG,
                               description=__doc__.split("\n\n")[0], argv=argv)
  return args if args.out else dataclasses.replace(args, out=args.default_out())


def _percent(rate) -> str:
  return "none yet" if rate is None else f"{rate:.1f} %"


def check_arguments(out: pathlib.Path, args: DeepArgs) -> None:
  """Refuses a folder of another run; a folder written before a field
  existed ran with that field's default."""
  files.check_resumable(out / "args.json", args.to_json(), may_differ=(),
                        what="a deep-RL run", defaults=DeepArgs().to_json())


def run(args: DeepArgs, echo=sys.stderr) -> pathlib.Path:
  """Trains and tests every seed of ``args`` into ``args.out``; returns results.json."""
  check_deep_extra()
  from mjsoccer.deeprl import learn
  from mjsoccer.deeprl import report
  out = pathlib.Path(args.out)
  with files.RunLock(out):  # Checks the folder, then makes it.
    check_arguments(out, args)
    with wall_time.InvocationClock(out) as clock:
      for seed in args.seeds:
        learn.train_seed(args, out, seed, progress=lambda seed, state: print(
            f"{args.row} seed {seed}: {state['control_steps']:,} control steps, training "
            f"shoot rate {_percent(state['curve'][-1]['shoot_rate'])}", file=echo, flush=True))
        report.test_all(args, out, seed)
      path = report.write(args, out, wall=clock.summary(outcome="finished"))
  print(f"written: {path}", file=echo)
  return path


def main(argv=None) -> int:
  args = parse_args(argv)
  return cli.run_resumable(PROG, lambda: run(args), out=args.out)


if __name__ == "__main__":
  raise SystemExit(main())
