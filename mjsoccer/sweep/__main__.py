"""``python -m mjsoccer.sweep``: a grid of training runs, tabulated across seeds."""

from __future__ import annotations

import sys

from mjsoccer.sweep import config, runner


def main(argv=None) -> int:
  sweep = config.parse_args(argv)
  try:
    runner.run(sweep)
  except KeyboardInterrupt:
    print("mjsoccer.sweep: interrupted; rerun the same command with the same --out to "
          "resume (finished runs are kept)", file=sys.stderr)
    return 130
  except (ValueError, RuntimeError) as error:
    print(f"mjsoccer.sweep: error: {error}", file=sys.stderr)
    return 2
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
