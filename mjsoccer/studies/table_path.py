"""How far apart two tables' basins are: the tables on the way from one to the other.

  python -m mjsoccer.studies.table_path --from LEARNED.npz --to ORBIT.npz --seed 0 --out runs/table_path

A table improved by changes of one state at a time (`branched_table`), or of
a few, can only reach a better table through better tables. This study
measures whether such a path exists between two Q^g tables on the same
design: the states where their greedy actions differ are ordered, and the
first ``k`` of them take the destination's actions, for ``k`` = 1, 2, 4, ...
up to all of them; each table on the way plays the same ``--trials`` trials
from random starts in `shoot` (or easy missions at ``--distance``; batched,
the greedy table held until its state changes, as a Q^g acts). The order is the destination's reliance, the
states its own trials enter most first (``order: "entries"``), and, as a
check that the shape is not the order's, ``--random-orders`` random orders.
Both directions are measured. A dip below both ends on every path says
that no sequence of small improving changes joins the two. Beside
results.json, paths.png draws each path's shoot rate against the states
changed.
"""

from __future__ import annotations

import pathlib
import time

import numpy as np
from matplotlib.figure import Figure

from mjsoccer import cli
from mjsoccer.learners import qtable_io
from mjsoccer.rollout import branches
from mjsoccer.studies import output
from mjsoccer.studies.branched_table import TIME_LIMIT_STEPS
from mjsoccer.studies.branched_table import start_table
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.tasks.memory_env import with_memory

PROG = "python -m mjsoccer.studies.table_path"
PATH_SEED = 5151
"""Trial i of seed s is placed by ``[PATH_SEED, s, i]``: apart from every test."""


def path_counts(n_differ: int) -> list[int]:
  """1, 2, 4, ... below ``n_differ``, then ``n_differ``; 0 first."""
  counts = [0]
  k = 1
  while k < n_differ:
    counts.append(k)
    k *= 2
  return counts + [n_differ] if n_differ else counts


def walk(play, source, destination, order, ends: tuple[int, int]) -> list[dict]:
  """Goals (``play(table)``'s) of ``source`` with its first ``k`` states of
  ``order`` taken from ``destination``, for each k of `path_counts`;
  ``ends`` are the goals of the two tables themselves, played already."""
  found = []
  for k in path_counts(len(order)):
    if k in (0, len(order)):
      goals = ends[0] if k == 0 else ends[1]
    else:
      table = source.copy()
      table[order[:k]] = destination[order[:k]]
      goals = play(table).goals
    found.append(dict(changed=k, goals=goals))
  return found


def run(options) -> dict:
  started = time.monotonic()
  tables, designs = zip(*(start_table(path) for path in (options.source, options.destination)))
  env = with_memory(BatchedVectorEnv("shoot", options.envs, seed=[options.seed, 5],
                                     nthread=options.threads), designs[0])
  seeds = [[PATH_SEED, options.seed, i] for i in range(options.trials)]

  def play(table):
    return branches.play_table(env, table, seeds, time_limit_steps=options.time_limit_steps,
                               mission_distance=options.distance)

  plays = [play(t) for t in tables]
  ends = tuple(p.goals for p in plays)
  rng = np.random.default_rng([options.seed, 11])
  differ = np.flatnonzero(tables[0] != tables[1])
  paths = []
  for name, (a, b) in (("from_to", (0, 1)), ("to_from", (1, 0))):
    orders = [("entries", differ[np.argsort(-plays[b].decisions[differ], kind="stable")])]
    orders += [(f"random{i}", rng.permutation(differ)) for i in range(options.random_orders)]
    for order_name, order in orders:
      steps = walk(play, tables[a], tables[b], order, (ends[a], ends[b]))
      paths.append(dict(direction=name, order=order_name, states=order.tolist(), path=steps,
                        lowest=min(s["goals"] for s in steps)))
      print(name, order_name, " ".join(f"{s['changed']}:{s['goals']}" for s in steps),
            flush=True)
  env.close()
  return dict(source=str(options.source), destination=str(options.destination),
              labels=list(options.labels) if options.labels else None, design=designs[0],
              seed=options.seed, trials=options.trials, distance=options.distance,
              time_limit_steps=options.time_limit_steps,
              states_differ=int(differ.size), goals=dict(source=ends[0], destination=ends[1]),
              paths=paths, every_path_dips_below_both_ends=all(
                  p["lowest"] < min(ends) for p in paths),
              wall_s=round(time.monotonic() - started, 1))


def plot(path, result: dict) -> pathlib.Path:
  """Each path of ``result`` (`run`'s) as shoot rate against states changed,
  written atomically as PNG to ``path``."""
  figure = Figure(figsize=(7.0, 4.5), dpi=120)
  axis = figure.subplots()
  colours = {"from_to": "C0", "to_from": "C3"}
  labels = result.get("labels") or [pathlib.Path(result[k]).name
                                    for k in ("source", "destination")]
  names = {"from_to": f"from {labels[0]} to {labels[1]}",
           "to_from": f"from {labels[1]} to {labels[0]}"}
  for path_ in result["paths"]:
    changed = [s["changed"] for s in path_["path"]]
    rates = [100 * s["goals"] / result["trials"] for s in path_["path"]]
    entries = path_["order"] == "entries"
    axis.plot(changed, rates, "-o" if entries else ":", markersize=3,
              color=colours[path_["direction"]], alpha=1.0 if entries else 0.6,
              label=f"{names[path_['direction']]}, "
                    + ("the destination's most entered first" if entries else path_["order"]))
  axis.set_xscale("symlog", linthresh=1)
  axis.set_xlabel(f"states changed to the other table's action (of {result['states_differ']})")
  starts = ("random starts" if result.get("distance") is None
            else f"easy missions at {result['distance']} m")
  axis.set_ylabel(f"shoot rate, {result['trials']} trials from {starts} (%)")
  axis.set_ylim(0, 100)
  axis.grid(alpha=0.3)
  axis.legend(fontsize=7, loc="upper left")
  return output.write_png(path, figure)


def main(argv=None) -> int:
  parser = cli.Parser(prog=PROG, description=__doc__.split("\n\n")[0])
  parser.add_argument("--from", dest="source", required=True, metavar="QG.npz",
                      help="a Q^g file: the path's start")
  parser.add_argument("--to", dest="destination", required=True, metavar="QG.npz",
                      help="a Q^g file on the same design: the path's end")
  parser.add_argument("--labels", type=cli.text_list, default=None,
                      help="two names for the tables in paths.png, e.g. learned,orbit "
                           "(default: their file names)")
  parser.add_argument("--seed", type=int, default=0, help="the trials' seed (default: %(default)s)")
  parser.add_argument("--trials", type=int, default=512,
                      help="trials each table plays (default: %(default)s)")
  parser.add_argument("--distance", type=float, default=None,
                      help="the trials' easy-mission distance in metres ([8]) (default: random "
                           "starts)")
  parser.add_argument("--time-limit-steps", type=int, default=TIME_LIMIT_STEPS,
                      help="control steps a trial has to score (default: %(default)s, a test's)")
  parser.add_argument("--random-orders", type=int, default=2,
                      help="random orders walked beside the destination's (default: %(default)s)")
  parser.add_argument("--envs", type=int, default=512, help="simulations (default: %(default)s)")
  parser.add_argument("--threads", type=int, default=2,
                      help="physics threads (default: %(default)s)")
  parser.add_argument("--out", required=True, help="the folder results.json goes to")
  options = parser.parse_args(argv)
  for flag in ("trials", "time_limit_steps", "envs", "threads"):
    if getattr(options, flag) < 1:
      parser.error(f"--{flag.replace('_', '-')} {getattr(options, flag)}: give a positive count")
  if options.labels is not None and len(options.labels) != 2:
    parser.error(f"--labels {','.join(options.labels)}: give two names, the --from table's "
                 "and the --to table's")
  if options.distance is not None and options.distance <= 0:
    parser.error(f"--distance {options.distance}: give a distance in metres > 0")
  if options.random_orders < 0:
    parser.error(f"--random-orders {options.random_orders}: give 0 or more")
  try:
    designs = {start_table(path)[1] for path in (options.source, options.destination)}
  except (qtable_io.QTableError, ValueError) as error:
    parser.error(str(error))
  if len(designs) > 1:
    parser.error(f"--from and --to are tables on different designs ({', '.join(sorted(designs))}); "
                 "give two Q^g files of one design")
  result = run(options)
  output.write(pathlib.Path(options.out), result)
  plot(pathlib.Path(options.out) / "paths.png", result)
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
