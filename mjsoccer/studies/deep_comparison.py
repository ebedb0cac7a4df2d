"""The deep agents beside tabular Q^g, at the same experience.

  python -m mjsoccer.studies.deep_comparison --deep sweeps/deep300,sweeps/deep1500 \\
      --tabular runs/qg_curve

Reads finished `python -m mjsoccer.deeprl` runs (run folders, or sweeps of
them: ``--kind deeprl``) and a `python -m mjsoccer.train` run whose Q^g has
greedy curves, groups the deep runs by agent, observation, training task and
budget (one run per seed), and writes to ``--out``:

* ``experience_<task>.png``: the greedy shooting rate on held-out trials
  against control steps of experience (log axis), from easy missions and from
  random starts, for every agent trained in that task (mean over seeds,
  min-max band; a colour per agent, a line style per budget), and in shoot
  for tabular Q^g;
* ``results.json`` and ``results.md``: per group, the shooting rate from
  random starts and from easy missions on Table 1's trials, steps to shoot
  and collisions per step from easy missions, each over the seeds' pooled
  trials with the 95 % cluster bootstrap interval of `mjsoccer.train`'s
  tables (seeds, then placements), and the training wall time per seed
  (mean, Student-t across seeds).
"""

from __future__ import annotations

import collections
import pathlib

from mjsoccer import atomic
from mjsoccer import cli
from mjsoccer import files
from mjsoccer import run_folder
from mjsoccer import stats
from mjsoccer.studies import output
from mjsoccer.training import plots

CURVES = (("greedy_easy_shoot_rate", "easy missions"), ("greedy_shoot_rate", "random starts"))
TEST_OPTIONS = ("eval_seed", "test_trials", "easy_eval_distance", "time_limit_steps", "design",
                "hold", "max_hold_steps", "n_bootstrap")
"""The options that make a run's test trials: a group's seeds must share them."""
TABULAR_NAME = "tabular Q^g (eq. 4)"
TASKS = ("shoot", "shoot_avoid")
BUDGET_LINESTYLES = ("-", "--", ":")  # the budgets of a plot, smallest first


def deep_runs(folders) -> list[pathlib.Path]:
  """The finished deep-RL run folders in ``folders`` (runs, or sweeps of them)."""
  found = []
  for folder in map(pathlib.Path, folders):
    candidates = sorted((folder / "runs").iterdir()) if (folder / "runs").is_dir() else [folder]
    for run in candidates:
      path = run_folder.results_path(run)
      if path.exists() and files.read_json(path)["extra"].get("kind") == "deeprl":
        found.append(run)
  if not found:
    raise ValueError(f"no finished deep-RL run in {', '.join(map(str, folders))}: give run "
                     "folders of python -m mjsoccer.deeprl or sweeps of them (--kind deeprl)")
  return found


def _trials(run, test: str, seed: int) -> list[stats.TrialResult]:
  return stats.trial_results(files.read_json(run_folder.deeprl_test_path(run, test, seed)))


def group_runs(runs) -> dict[tuple, dict]:
  """Runs grouped by (row, task, steps): seed -> its figures and curve."""
  groups: dict[tuple, dict] = collections.defaultdict(dict)
  for run in runs:
    results = files.read_json(run_folder.results_path(run))
    args = results["args"]
    row = next(iter(results["methods"]))
    if "easy" not in results["extra"]["tables"]:
      raise ValueError(f"{run} has no easy-mission test (it ran with --easy-eval-distance "
                       "none): the comparison needs both start distributions")
    for seed_text, training in results["extra"]["training"].items():
      key = (row, args["task"], args["steps"])
      if int(seed_text) in groups[key]:
        raise ValueError(f"seed {seed_text} of {_label(key)} is in two runs (the second: {run}); "
                         "give each seed's run once")
      groups[key][int(seed_text)] = dict(
          trials={test: _trials(run, test, int(seed_text)) for test in ("main", "easy")},
          test_options={option: args.get(option) for option in TEST_OPTIONS},
          wall_s=training["wall_s"] - training.get("greedy_curve_s", 0.0),
          greedy_trials=args.get("greedy_trials"),
          control_steps=training["control_steps"],
          curve=[dict(step=p["control_steps"], **{k: p[k] for k, _ in CURVES if k in p})
                 for p in training["curve"]])
  return dict(groups)


def _budget(steps: int) -> str:
  """300000 -> '300k', 1500000 -> '1.5M'."""
  if steps >= 1_000_000:
    return f"{steps / 1_000_000:g}M"
  return f"{steps / 1000:g}k" if steps >= 1000 else str(steps)


def _label(key: tuple) -> str:
  row, task, steps = key
  return f"{row} ({task}, {_budget(steps)})"


def summary_rows(groups: dict[tuple, dict]) -> list[dict]:
  """Per group, each test's metrics over its seeds' pooled trials with the
  cluster bootstrap interval of `mjsoccer.train`'s tables (seeds, then
  placements within them), and the per-seed shooting rates."""
  rows = []
  for key, seeds in sorted(groups.items()):
    row, task, steps = key
    first = seeds[min(seeds)]
    options = first["test_options"]
    differ = [option for option in TEST_OPTIONS
              if len({repr(s["test_options"][option]) for s in seeds.values()}) > 1]
    if differ:
      raise ValueError(f"the seeds of {_label(key)} were tested on different trials (their "
                       f"{', '.join('--' + o.replace('_', '-') for o in differ)} differ); rerun "
                       "them with the same test options")
    entry = dict(agent=row, task=task, steps=steps, seeds=sorted(seeds),
                 test_trials=options["test_trials"], greedy_trials=first["greedy_trials"],
                 easy_distance=options["easy_eval_distance"],
                 wall_s_per_seed=stats.seed_interval([s["wall_s"] for s in seeds.values()],
                                                      (0.0, None)))
    for test in ("main", "easy"):
      summary = stats.summarise({row: {s: seeds[s]["trials"][test] for s in sorted(seeds)}},
                                n_bootstrap=options["n_bootstrap"], seed=options["eval_seed"])[row]
      entry[test] = {metric: summary[metric] for metric in stats.METRICS}
      entry[test]["per_seed_shoot_rate"] = [summary["per_seed"][str(s)][stats.SHOOT_RATE]
                                            for s in sorted(seeds)]
    rows.append(entry)
  return rows


def tabular_settings(run) -> dict:
  """How a training run tested Q^g's greedy curve."""
  args = files.read_json(pathlib.Path(run) / "args.json")
  return {k: args[k] for k in ("greedy_trials", "greedy_interval", "qg_steps")}


def tabular_curves(run) -> dict[int, list[dict]]:
  """Q^g's greedy points of a training run, by seed."""
  run = pathlib.Path(run)
  found = {}
  for seed_dir in sorted(run_folder.phase_dir(run, "qg", 0).parent.glob("seed*")):
    points = files.read_json(seed_dir / "curve.json")
    found[int(seed_dir.name[len("seed"):])] = [
        dict(step=p["step"], **{k: p[k] for k, _ in CURVES if k in p})
        for p in points if "greedy_shoot_rate" in p]
  if not any(found.values()):
    raise ValueError(f"{run} has no greedy curve of Q^g: train it with --greedy-tables qg "
                     "(the default) and --greedy-trials above 0")
  return found


def plot(path, groups: dict[tuple, dict], tabular: dict[int, list[dict]] | None, task: str):
  """The agents trained in ``task`` (and, in shoot, tabular Q^g: both learn and
  are tested there) against control steps of experience, on a log axis: one
  colour per agent and observation, one line style per budget."""
  keys = sorted(key for key in groups if key[1] == task)
  if not keys:
    return None
  colors = {row: f"C{i % 10}" for i, row in enumerate(sorted({key[0] for key in keys}))}
  dashes = dict(zip(sorted({key[2] for key in keys}), BUDGET_LINESTYLES, strict=False))
  curves, styles = {}, {}
  for key in keys:
    name = f"{key[0]}, {_budget(key[2])}"
    curves[name] = {seed: entry["curve"] for seed, entry in groups[key].items()}
    styles[name] = (colors[key[0]], dashes.get(key[2], "-."))
  if tabular and task == "shoot":
    curves[TABULAR_NAME] = tabular
    styles[TABULAR_NAME] = ("black", "-")
  names = tuple(curves)
  return plots.plot_curves(path, curves, [
      plots.CurvePanel(f"Greedy shooting rate in {task}, {where}", metric,
                       "shooting rate (%), held-out trials", names, styles=styles,
                       xscale="log", legend=where == "random starts")
      for metric, where in CURVES])


def _cell(interval: dict, digits: int = 1) -> str:
  if interval["mean"] is None:
    return "—"
  low, high = interval["ci95"]
  text = f"{interval['mean']:.{digits}f}"
  return text if low is None else f"{text} [{low:.{digits}f}, {high:.{digits}f}]"


def budget_table(rows: list[dict], task: str) -> list[str]:
  """Markdown lines: the shooting rates of the agents trained in ``task``, a
  pair of columns per budget (a cell on fewer seeds than the most says so)."""
  rows = [row for row in rows if row["task"] == task]
  if not rows:
    return []
  budgets = sorted({row["steps"] for row in rows})
  most = max(len(row["seeds"]) for row in rows)
  by_key = {(row["agent"], row["steps"]): row for row in rows}
  lines = ["| agent | " + " | ".join(f"{_budget(b)}: random starts | {_budget(b)}: easy missions"
                                      for b in budgets) + " |",
           "|---|" + "---|---|" * len(budgets)]
  for agent in sorted({row["agent"] for row in rows}):
    cells = []
    for budget in budgets:
      row = by_key.get((agent, budget))
      if row is None:
        cells += ["not run", "not run"]
        continue
      n_seeds = len(row["seeds"])
      fewer = "" if n_seeds == most else f" ({n_seeds} seed{'s' * (n_seeds != 1)})"
      cells += [_cell(row["main"][stats.SHOOT_RATE]) + fewer,
                _cell(row["easy"][stats.SHOOT_RATE]) + fewer]
    lines.append(f"| `{agent}` | " + " | ".join(cells) + " |")
  return lines


def markdown(rows: list[dict], plotted: list[str], tabular: dict | None) -> str:
  trials = sorted({row["test_trials"] for row in rows})
  distances = sorted({row["easy_distance"] for row in rows})
  greedy = sorted({row["greedy_trials"] for row in rows if row["greedy_trials"]})
  lines = ["# Deep agents on the same camera", "",
           "Each row: one agent, observation, training task and budget (control steps per "
           f"seed), tested deterministically on Table 1's {'/'.join(map(str, trials))} common "
           "trials per seed and start distribution (easy missions within "
           f"{'/'.join(map(str, distances))} m) in shoot_avoid against the paper's enemy. "
           "Metrics over the seeds' pooled trials [95 % cluster bootstrap over seeds, then "
           "placements, as in mjsoccer.train's tables]; training wall time per seed without "
           "its greedy-curve tests (mean [Student-t 95 % across seeds]).", ""]
  for task in TASKS:
    table = budget_table(rows, task)
    if table:
      lines += [f"Shooting rate (%) of the agents trained in {task}, by budget:", "", *table, ""]
  lines += ["Every measure:", "",
           "| agent | task | steps | seeds | random starts: shoot % | easy missions: shoot % "
           "| per seed | steps to shoot | collisions / step | training wall per seed (s) |",
           "|---|---|---|---|---|---|---|---|---|---|"]
  for row in rows:
    easy = row["easy"]
    lines.append(
        f"| `{row['agent']}` | {row['task']} | {row['steps']:,} | {len(row['seeds'])} "
        f"| {_cell(row['main'][stats.SHOOT_RATE])} | {_cell(easy[stats.SHOOT_RATE])} "
        f"| {', '.join(f'{v:.0f}' for v in easy['per_seed_shoot_rate'])} "
        f"| {_cell(easy[stats.STEPS_TO_SHOOT])} | {_cell(easy[stats.COLLISIONS_PER_STEP], 3)} "
        f"| {_cell(row['wall_s_per_seed'], 0)} |")
  tabular_text = ("" if tabular is None else
                  f" (tabular Q^g: {tabular['greedy_trials']} trials of each every "
                  f"{tabular['greedy_interval']:,} steps, also learned and tested in shoot)")
  lines += ["", f"Greedy shooting rate on {'/'.join(map(str, greedy))} held-out trials of each "
            "start distribution at every checkpoint, against control steps of experience, for "
            f"the agents trained in each task{tabular_text}:", ""]
  lines += [f"![{task}](experience_{task}.png)" for task in plotted] + [""]
  return "\n".join(lines)


def main(argv=None) -> int:
  parser = output.parser("deep_comparison", __doc__.split("\n\n")[0])
  parser.add_argument("--deep", type=cli.text_list, required=True,
                      help="deep-RL run folders or sweeps of them, comma list")
  parser.add_argument("--tabular", default=None,
                      help="a python -m mjsoccer.train run whose Q^g has greedy curves "
                           "(drawn beside the agents); none: the agents alone")
  options = parser.parse_args(argv)
  try:
    groups = group_runs(deep_runs(options.deep))
    rows = summary_rows(groups)
    tabular = tabular_curves(options.tabular) if options.tabular else None
  except (ValueError, FileNotFoundError) as error:
    parser.error(str(error))
  out = pathlib.Path(options.out)
  out.mkdir(parents=True, exist_ok=True)
  plotted = [task for task in TASKS
             if plot(out / f"experience_{task}.png", groups, tabular, task) is not None]
  settings = tabular_settings(options.tabular) if options.tabular else None
  atomic.write_bytes(out / "results.md", markdown(rows, plotted, settings).encode())
  files.write_json_atomic(out / "results.json", dict(
      rows=rows, deep=list(options.deep), tabular=options.tabular,
      curves={_label(k): {str(s): e["curve"] for s, e in v.items()} for k, v in groups.items()},
      tabular_curves={str(s): c for s, c in (tabular or {}).items()}))
  print(f"written: {out / 'results.md'}")
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
