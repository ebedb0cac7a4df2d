"""Which module W-learning hands each state to.

    python docs/experiments/w_learning_winners.py RUN_DIR [RUN_DIR ...]

For each run folder's learned W-tables (``qtables/w_learning_w{g,r}_seed<k>.npz``,
every seed found), prints the share of the 3,509 (s^g, s^r) pairs in which
Q^r chooses (W^r(s^r) > W^g(s^g)), that share for each s^r, and the spread of
W^g and W^r, as one JSON line per seed.
"""

from __future__ import annotations

import json
import pathlib
import re
import sys

import numpy as np

from mjsoccer.learners import qtable_io
from mjsoccer.perception import states


def winners(run_dir: pathlib.Path, seed: int) -> dict:
  tables = {}
  for module in ("g", "r"):
    path = run_dir / "qtables" / f"w_learning_w{module}_seed{seed}.npz"
    tables[module] = qtable_io.load_qtable(path, expected_space=module,
                                           expected_kind=qtable_io.KIND_W).values[:, 0]
  r_chooses = tables["r"][None, :] > tables["g"][:, None]
  return dict(run=str(run_dir), seed=seed, r_chooses=round(float(r_chooses.mean()), 4),
              r_chooses_by_s_r={states.state_label("r", r): round(float(r_chooses[:, r].mean()), 3)
                                for r in range(states.N_STATES_R)},
              w_g_quantiles=[round(float(q), 4) for q in np.quantile(tables["g"], [0, .5, .9, 1])],
              w_r=[round(float(w), 3) for w in tables["r"]])


def main(argv: list[str]) -> None:
  if not argv:
    raise SystemExit(__doc__)
  for run in map(pathlib.Path, argv):
    seeds = sorted(int(m.group(1)) for p in (run / "qtables").glob("w_learning_wg_seed*.npz")
                   if (m := re.search(r"seed(\d+)\.npz$", p.name)))
    if not seeds:
      raise SystemExit(f"{run} has no W-learning tables (qtables/w_learning_wg_seed<k>.npz); "
                       "train it with --method w_learning")
    for seed in seeds:
      print(json.dumps(winners(run, seed)), flush=True)


if __name__ == "__main__":
  main(sys.argv[1:])
