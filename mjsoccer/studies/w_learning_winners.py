"""Which module does W-learning hand each state to?

For each run folder's learned W-tables (``qtables/w_learning_w{g,r}_seed<k>.npz``,
every seed found): the share of the 3,509 (s^g, s^r) pairs in which Q^r
chooses (W^r(s^r) > W^g(s^g)), that share for each s^r, and the spread of
W^g and W^r.

  python -m mjsoccer.studies.w_learning_winners --runs RUN_DIR[,RUN_DIR...]
"""

from __future__ import annotations

import pathlib
import re

import numpy as np

from mjsoccer import cli
from mjsoccer import run_folder
from mjsoccer.learners import qtable_io
from mjsoccer.perception import states
from mjsoccer.studies import output


def winners(run_dir: pathlib.Path, seed: int) -> dict:
  tables = {}
  for module in ("g", "r"):
    path = run_folder.qtable_path(run_dir, f"w_learning_w{module}", seed)
    tables[module] = qtable_io.load_qtable(path, expected_space=module,
                                           expected_kind=qtable_io.KIND_W).values[:, 0]
  r_chooses = tables["r"][None, :] > tables["g"][:, None]
  return dict(run=str(run_dir), seed=seed, r_chooses=round(float(r_chooses.mean()), 4),
              r_chooses_by_s_r={states.state_label("r", r): round(float(r_chooses[:, r].mean()), 3)
                                for r in range(states.N_STATES_R)},
              w_g_quantiles=[round(float(q), 4) for q in np.quantile(tables["g"], [0, .5, .9, 1])],
              w_r=[round(float(w), 3) for w in tables["r"]])


def seeds_of(run_dir: pathlib.Path) -> list[int]:
  """The seeds whose W^g table the run folder holds."""
  found = (re.search(r"seed(\d+)\.npz$", p.name)
           for p in run_folder.qtables_dir(run_dir).glob("w_learning_wg_seed*.npz"))
  return sorted(int(m.group(1)) for m in found if m)


def main(argv=None) -> int:
  parser = output.parser("w_learning_winners", __doc__)
  parser.add_argument("--runs", required=True, type=cli.text_list, help="run folders, comma list")
  args = parser.parse_args(argv)
  rows = []
  for run in map(pathlib.Path, args.runs):
    seeds = seeds_of(run)
    if not seeds:
      parser.error(f"{run} has no W-learning tables (qtables/w_learning_wg_seed<k>.npz); "
                   "train it with --method w_learning")
    rows += [winners(run, seed) for seed in seeds]
  output.write(args.out, dict(rows=rows))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
