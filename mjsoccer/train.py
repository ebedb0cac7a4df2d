"""``python -m mjsoccer.train``: reproduce the paper's Table 1 with one command.

With no arguments it learns Q^g in the shoot task and Q^r in the avoid task,
builds and evaluates every coordination method, learns ``learn`` and
``scratch``, and writes results.json, results.md, learning curves, Q-tables,
videos and Rerun recordings under runs/<name>. ``--preset quick`` is a smoke
run; ``--help`` lists every argument.
"""

from __future__ import annotations

from mjsoccer import cli
from mjsoccer.deeprl.config import taught_runner
from mjsoccer.training import config
from mjsoccer.training import pipeline


def main(argv=None) -> int:
  args = pipeline.with_default_out(config.parse_args(argv))
  return cli.run_resumable("mjsoccer", lambda: pipeline.run(
      args, taught_runner=taught_runner(args)), out=args.out)


if __name__ == "__main__":
  raise SystemExit(main())
