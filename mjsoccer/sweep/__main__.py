"""``python -m mjsoccer.sweep``: a grid of training runs, tabulated across seeds."""

from __future__ import annotations

from mjsoccer import cli
from mjsoccer.sweep import config
from mjsoccer.sweep import runner


def main(argv=None) -> int:
  sweep = runner.with_default_out(config.parse_args(argv))
  return cli.run_resumable("mjsoccer.sweep", lambda: runner.run(sweep),
                           "; finished runs are kept", out=sweep.out)


if __name__ == "__main__":
  raise SystemExit(main())
