"""``python -m mjsoccer.train``: reproduce the paper's Table 1 with one command.

With no arguments it learns Q^g in the shoot task and Q^r in the avoid task,
builds and evaluates every coordination method, learns ``learn`` and
``scratch``, and writes results.json, results.md, learning curves, Q-tables,
videos and Rerun recordings under runs/<name>. ``--preset quick`` is a smoke
run; ``--help`` lists every argument.
"""

from __future__ import annotations

import sys

from mjsoccer.training import config, pipeline


def main(argv=None) -> int:
  args = config.parse_args(argv)
  try:
    pipeline.run(args)
  except KeyboardInterrupt:
    print("mjsoccer: interrupted; rerun the same command with the same --out to resume",
          file=sys.stderr)
    return 130
  except (ValueError, RuntimeError) as error:
    print(f"mjsoccer: error: {error}", file=sys.stderr)
    return 2
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
