"""A finished run's results: its tests gathered into Table 1 per design and
start distribution, the collision measures, the transfer gap, the curves,
and results.json, results.md and the plots written from them."""

from __future__ import annotations

import pathlib

import numpy as np

from mjsoccer import files
from mjsoccer import run_folder
from mjsoccer import stats
from mjsoccer.learners import coordination
from mjsoccer.learners import decisions
from mjsoccer.learners import qtable_io
from mjsoccer.perception import memory
from mjsoccer.training import evaluation
from mjsoccer.training import plots
from mjsoccer.training import results_json
from mjsoccer.training import results_md
from mjsoccer.training import samples
from mjsoccer.training import scale_report
from mjsoccer.training import selfplay
from mjsoccer.training import versions
from mjsoccer.training.config import LEARNED_ENEMY
from mjsoccer.training.config import TrainArgs


def _eval_records(args: TrainArgs, test: str) -> dict:
  """method -> seed -> that seed's test trials of ``test``, as written (read once)."""
  return {method: {seed: files.read_json(run_folder.eval_path(args.out, method, seed, test))
                   for seed in args.seeds}
          for method in args.all_methods}


def _design_records(args: TrainArgs, records: dict, design: str) -> dict:
  """One design's rows of `_eval_records`, under the methods' plain names."""
  return {method: records[decisions.with_design(method, design)] for method in args.methods}


def design_text(design: str) -> str:
  """A state design, in words, for the tables' headings."""
  spec = memory.get_design(design)
  sizes = " / ".join(str(memory.space_size(memory.space_name(space, spec)))
                     for space in ("g", "r", "c"))
  if design == memory.PAPER:
    return f"the paper's states (S^g / S^r / S^c: {sizes})"
  taught = (", its Q^g a camera-only student of a teacher that read the true poses in "
            "simulation" if decisions.is_taught(design) else "")
  return f"state design {design}, {spec.description}{taught} (S^g / S^r / S^c: {sizes})"


def _trials(records: dict) -> dict:
  """`_eval_records` as `stats.TrialResult` lists, for the summaries."""
  return {method: {seed: stats.trial_results(trials) for seed, trials in by_seed.items()}
          for method, by_seed in records.items()}


def _reference_trials(args: TrainArgs, test: str) -> dict:
  """The reference rows' trials: each hand-written policy's one run, and the
  taught designs' teacher, one per seed."""
  found = {policy: {0: stats.trial_results(files.read_json(
      run_folder.reference_path(args.out, policy, test)))} for policy in args.reference_rows}
  for row in args.teacher_rows:
    found[row] = {seed: stats.trial_results(files.read_json(
        run_folder.eval_path(args.out, row, seed, test))) for seed in args.seeds}
  return found


def transfer_gap(args: TrainArgs) -> dict | None:
  """The same greedy policy on the same trials, with projected and rendered states."""
  method = evaluation.TRANSFER_METHOD
  if method not in args.all_methods or not args.gap_trials:  # The paper's states' only_qg.
    return None
  seed, test = args.seeds[0], evaluation.gap_test(args)
  rendered = files.read_json(run_folder.eval_path(args.out, method, seed, test, "rendered"))
  projected = files.read_json(run_folder.eval_path(args.out, method, seed, test, "projected"))
  pairs = [(r["success"], p["success"]) for r, p in zip(rendered, projected)]
  rendered_rate = 100.0 * sum(r for r, _ in pairs) / len(pairs)
  projected_rate = 100.0 * sum(p for _, p in pairs) / len(pairs)
  return dict(method=method, seed=seed, test=test,
              mission_distance=evaluation.test_distance(args, test), trials=len(pairs),
              rendered_shoot_rate=round(rendered_rate, 2),
              projected_shoot_rate=round(projected_rate, 2),
              same_outcome=sum(r == p for r, p in pairs))


CONTACT_LENGTH_BINS = (1, 2, 6, 16, 31, 101)
"""Lower edges of the contact-length histogram (control steps): 1, 2-5, 6-15, 16-30,
31-100, 101+."""


def _bin_labels() -> list[str]:
  edges = CONTACT_LENGTH_BINS
  labels = [str(lo) if hi - lo == 1 else f"{lo}-{hi - 1}" for lo, hi in zip(edges, edges[1:])]
  return labels + [f"{edges[-1]}+"]


def collision_measures(records: dict) -> dict:
  """Per method, over every test trial of `_eval_records`: contact steps per
  step (Table 1's measure), contact onsets per step, the mean length of a
  contact (steps), and how contact lengths are distributed (`CONTACT_LENGTH_BINS`)."""
  measures = {}
  for method, by_seed in records.items():
    trials = [t for seed_trials in by_seed.values() for t in seed_trials]
    steps = sum(t["steps"] for t in trials)
    contact = sum(t["collisions"] for t in trials)
    onsets = sum(t.get("collision_onsets", 0) for t in trials)
    lengths = np.array([n for t in trials for n in t.get("contact_lengths", ())], np.int64)
    counts = np.bincount(np.digitize(lengths, CONTACT_LENGTH_BINS) - 1,
                         minlength=len(CONTACT_LENGTH_BINS))
    measures[method] = dict(
        contact_steps_per_step=contact / steps if steps else None,
        onsets_per_step=onsets / steps if steps else None,
        mean_contact_steps=contact / onsets if onsets else None,
        median_contact_steps=float(np.median(lengths)) if lengths.size else None,
        longest_contact_steps=int(lengths.max()) if lengths.size else None,
        contact_length_histogram=dict(zip(_bin_labels(), counts.tolist())))
  return measures


def _collision_note(measures: dict) -> list[str]:
  parts = []
  for method, m in measures.items():
    if m["contact_steps_per_step"] is None:
      continue
    length = "no contact" if m["mean_contact_steps"] is None else (
        f"contacts last {m['mean_contact_steps']:.1f} steps on average, median "
        f"{m['median_contact_steps']:.0f}, longest {m['longest_contact_steps']}; by length "
        + ", ".join(f"{k}: {v}" for k, v in m["contact_length_histogram"].items()))
    parts.append(f"{method} {m['contact_steps_per_step']:.4f} / {m['onsets_per_step']:.4f} "
                 f"({length})")
  if not parts:
    return []
  return ["Collisions per step counted two ways, contact steps / contact onsets (a contact "
          "that begins); Table 1 uses contact steps. " + "; ".join(parts) + "."]


def _transfer_note(gap: dict | None) -> list[str]:
  if gap is None:
    return []
  where = ("random starts" if gap["mission_distance"] is None
           else f"easy missions at {gap['mission_distance']} m")
  return [f"Transfer gap: on the same {gap['trials']} test trials ({where}; placements, enemy "
          f"streams and ties shared), greedy {gap['method']} of seed {gap['seed']} shot "
          f"{gap['rendered_shoot_rate']:.1f} % with the rendered camera's states and "
          f"{gap['projected_shoot_rate']:.1f} % with states projected from the geometry (what "
          f"the batched simulator sees); {gap['same_outcome']} of {gap['trials']} trials ended "
          "the same way."]


GREEDY_SUFFIX = plots.GREEDY_SUFFIX
"""Curve name of a table's greedy tests (random starts), beside its exploring behaviour."""
EASY_GREEDY_SUFFIX = plots.EASY_GREEDY_SUFFIX
"""Curve name of a table's greedy tests from easy missions."""


def _greedy_curve(points: list[dict]) -> list[dict]:
  return [dict(step=p["step"], shoot_rate=p["greedy_shoot_rate"],
               collisions_per_step=p.get("greedy_collisions_per_step"))
          for p in points if "greedy_shoot_rate" in p]


def _easy_greedy_curve(points: list[dict]) -> list[dict]:
  return [dict(step=p["step"], shoot_rate=p["greedy_easy_shoot_rate"])
          for p in points if "greedy_easy_shoot_rate" in p]


def _curves(args: TrainArgs) -> dict:
  """Learning curves by name and seed: each table's exploring behaviour in
  training, and its greedy policy's tests under "<name> greedy" (random
  starts) and "<name> greedy, easy missions"."""
  curves = {}
  names = ("qg", "qr") + tuple(  # Q^g and Q^r of the paper's states are always learned.
      decisions.with_design(n, d) for d in args.states for n in ("qg", *args.learned_methods)
      if (d, n) != (memory.PAPER, "qg"))
  for name in names:
    curves[name] = {seed: files.read_json(run_folder.curve_path(args.out, name, seed))
                    for seed in args.seeds}
    for suffix, select in ((GREEDY_SUFFIX, _greedy_curve),
                           (EASY_GREEDY_SUFFIX, _easy_greedy_curve)):
      greedy_points = {seed: select(points) for seed, points in curves[name].items()}
      if any(greedy_points.values()):
        curves[name + suffix] = greedy_points
  return curves


NOTES = (
    "A 'step' is one control step of 1/30 s, the paper's video rate; the paper does not say "
    "what its steps were, so steps-to-shoot compares only in order of magnitude.",
    "Our simulator is MuJoCo with a rendered 30-degree camera and HSV segmentation; the paper's "
    "was a 2-D simulation of its own, and its initial placements and enemy speed are unknown; "
    "our enemy is as fast as the robot.",
)


EVAL_SOURCE_NOTES = {
    "batched": "Table 1's test trials ran on the batched simulator (projected states); each "
               "trial's placement, lost side, enemy coins and moves and tie-breaking are its "
               "own draws, so every method meets the same trials, whatever batch slot each "
               "ran in; the transfer-gap note checks the rendered camera.",
    "rendered": "Table 1's test trials used the rendered camera, each trial's draws its own.",
    "projected": "Table 1's test trials ran in one dm_control env with projected states, each "
                 "trial's draws its own."}


def distribution_text(distance: float | None) -> str:
  """Where a test's trials start, in words."""
  if distance is None:
    return ("random starts: non-overlapping placements of robot, ball and enemy anywhere on "
            "the field, the robot facing any way")
  return (f"easy missions: the ball within {distance} m of the goal, the robot behind it, "
          "the enemy anywhere")


def _notes(args: TrainArgs) -> list[str]:
  notes = list(NOTES)
  if args.sim == "batched":
    notes.append(f"The tables were learned on the batched, render-free simulator ({args.num_envs} "
                 "simulations in one mujoco.batch.Batch, states projected from the geometry "
                 "through the same quantisers as the camera's).")
  else:
    notes.append("The tables were learned on the rendered camera (--sim rendered).")
  notes.append(EVAL_SOURCE_NOTES[args.eval_sim])
  for test in evaluation.tests_run(args):
    notes.append(f"Table 1 {'(main)' if test == 'main' else 'again'}: "
                 f"{distribution_text(evaluation.test_distance(args, test))}.")
  reached = {}  # Where each seed's curriculum stood when Q^g's budget ran out.
  for seed in args.seeds:
    path = run_folder.qtable_path(args.out, "qg", seed)
    if path.exists():
      reached[seed] = qtable_io.load_qtable(path).metadata["extra"].get("final_mission_distance")
  if reached:
    text = ", ".join(f"seed {seed}: {'the whole field' if d is None else f'{d:.2f} m'}"
                     for seed, d in sorted(reached.items()))
    notes.append(f"When Q^g's {args.qg_steps:,} training steps ran out, its easy missions "
                 f"had reached these ball-to-goal distances: {text}.")
  if args.replay_updates:
    notes.append(f"Each real transition was followed by {args.replay_updates} replayed ones "
                 "(experience replay); --replay-updates 0 is the paper's online Q-learning.")
  return notes


def _test_table(args: TrainArgs, test: str, records: dict,
                design: str = memory.PAPER) -> results_md.TestTable:
  """The summarised Table 1 of one test set and one design, from its
  `_design_records`."""
  trials = _trials(records)
  summary = stats.summarise(trials, n_bootstrap=args.n_bootstrap, seed=args.eval_seed)
  comparisons = (results_json.comparisons(trials, reference="learn", n_bootstrap=args.n_bootstrap,
                                    seed=args.eval_seed)
                 if "learn" in args.methods and len(args.methods) > 1 else None)
  references = (stats.summarise(_reference_trials(args, test), n_bootstrap=args.n_bootstrap,
                                seed=args.eval_seed)
                if args.reference_rows or args.teacher_rows else None)
  distribution = distribution_text(evaluation.test_distance(args, test))
  if args.memory_designs:
    distribution = f"{design_text(design)}; {distribution}"
  return results_md.TestTable(distribution, summary, comparisons, references)


def training_cost(args: TrainArgs) -> dict:
  """Per method and seed: the control steps and wall seconds of learning its
  tables (wall None if a table's time was not recorded)."""
  cost: dict = {}
  for method in args.all_methods:
    base, design = decisions.split_job(method)
    for seed in args.seeds:
      steps, wall = 0, 0.0
      for name in (decisions.with_design(n, design)
                   for n in coordination.get_coordination(base).cost_tables):
        record = files.read_json(run_folder.done_path(args.out, name, seed))
        steps += int(record["steps"])
        wall = None if wall is None or "wall_s" not in record else wall + record["wall_s"]
      cost.setdefault(method, {})[str(seed)] = dict(
          steps=steps, wall_s=None if wall is None else round(wall, 1))
  return cost


def physics_faults(args: TrainArgs, records: dict) -> dict:
  """Trials that ended as physics faults (MuJoCo warned in their simulation):
  ``{"training": {table/seed: count}, "tests": {test: {method/seed: count}}}``,
  nonzero counts only."""
  tables = sorted({decisions.with_design(name, decisions.split_job(method)[1])
                   for method in args.all_methods
                   for name in coordination.get_coordination(decisions.split_job(method)[0]).cost_tables})
  training = {}
  for name in tables:
    for seed in args.seeds:
      count = files.read_json(run_folder.done_path(args.out, name, seed)).get("faults", 0)
      if count:
        training[f"{name}/{seed}"] = count
  tests = {test: {f"{method}/{seed}": count for method, by_seed in by_method.items()
                  for seed, trials in by_seed.items()
                  if (count := sum(bool(t.get("fault")) for t in trials))}
           for test, by_method in records.items()}
  return dict(training=training, tests={t: c for t, c in tests.items() if c})


def _faults_note(faults: dict) -> list[str]:
  rule = ("a trial whose physics failed (MuJoCo warned in its simulation) ended there, "
          "taught nothing, and its simulation was placed anew; a failed test trial counts "
          "as no goal")
  if not faults["training"] and not faults["tests"]:
    return [f"Physics faults: none ({rule})."]
  parts = [f"training {', '.join(f'{k}: {v}' for k, v in faults['training'].items())}"
           ] if faults["training"] else []
  parts += [f"test {test} {', '.join(f'{k}: {v}' for k, v in counts.items())}"
            for test, counts in faults["tests"].items()]
  return [f"Physics faults ({rule}): {'; '.join(parts)}."]


def write_report(args: TrainArgs, wall: dict, echo) -> dict:
  """results.json, results.md and the plots of a finished run (``wall``: its
  wall_time.json as of now, every invocation listed)."""
  out = pathlib.Path(args.out)
  records = {test: _eval_records(args, test) for test in evaluation.tests_run(args)}
  design_tables = {(test, design): _test_table(args, test,
                                               _design_records(args, records[test], design), design)
                   for design in args.states for test in records}
  tables = {test: _named_rows(args, test, design_tables) for test in records}
  main = tables["main"]
  shown = [design_tables[key] for key in design_tables]  # results.md: per design, per test.
  curves = _curves(args)
  written = []  # The plots' file names.
  if args.learned_methods:
    names = [n for m in args.learned_methods
             for n in (m, m + GREEDY_SUFFIX, m + EASY_GREEDY_SUFFIX) if n in curves]
    plots.plot_learning_curves(out / "learning_curves.png", curves, names=names)
    written.append("learning_curves.png")
  reference_lines = _reference_lines(tables["main"])
  shoot_names = [n for d in args.states
                 for n in (decisions.with_design("qg", d) + suffix
                           for suffix in ("", GREEDY_SUFFIX, EASY_GREEDY_SUFFIX))
                 if n in curves]
  plots.plot_behaviour_curves(out / "behaviour_curves.png", curves, shoot_names=shoot_names,
                               reference_lines=reference_lines)
  written.append("behaviour_curves.png")
  recorded = []
  recordings = {method: samples.manifest(args, method) for method in args.recorded_methods}
  for method in args.recorded_methods:  # Written by the samples jobs.
    recorded += samples.sample_paths(args, method)
  selfplay_curves = selfplay.read_curves(args) if args.enemy_mode == LEARNED_ENEMY else {}
  if selfplay_curves:
    selfplay.plot_curves(out / "selfplay_curves.png", selfplay_curves)
    written.append("selfplay_curves.png")
  gap = transfer_gap(args)
  collisions = {test: collision_measures(records[test]) for test in tables}
  faults = physics_faults(args, records)
  scale_figures = scale_report.measure(args)
  extra = dict(wall_time_s=wall["total_s"], wall_time=wall, training_cost=training_cost(args),
               comparisons=main.comparisons, plots=written,
               design_comparisons={d: {t: design_tables[(t, d)].comparisons for t in records}
                                   for d in args.memory_designs} or None,
               transfer_gap=gap, collision_measures=collisions, physics_faults=faults,
               scales=scale_figures,
               references={t: table.references for t, table in tables.items()},
               tables={t: dict(distribution=table.distribution, summary=table.summary,
                               comparisons=table.comparisons)
                       for t, table in tables.items() if t != "main"},
               recordings=recorded, curves=curves, selfplay=selfplay_curves or None,
               qtables=sorted(str(p.relative_to(out)) for p in run_folder.qtables_dir(out).glob("*.npz")))
  results_json.write_results_json(run_folder.results_path(out), main.summary, args=args.to_json(),
                            versions=versions.versions(), extra=extra)
  first = shown[0]
  results_md.write_results_md(out / "results.md", first.summary, first.comparisons, args=args.to_json(),
                          wall_time_s=wall["total_s"], invocations=len(wall["invocations"]),
                          notes=_notes(args) + _transfer_note(gap)
                          + (selfplay.notes(args, selfplay_curves) if selfplay_curves else [])
                          + _collision_note(collisions["main"]) + _faults_note(faults),
                          distribution=first.distribution, references=first.references,
                          extra_tables=shown[1:], recordings=recordings,
                          sections=scale_report.markdown(scale_figures))
  return main.summary


def _named_rows(args: TrainArgs, test: str, design_tables: dict) -> results_md.TestTable:
  """Every design's rows of one test in one table, named ``method@design``
  beyond the paper's design; the paper's comparisons (each design's own are
  in results.json's ``design_comparisons``)."""
  summary = {decisions.with_design(method, design): entry
             for design in args.states
             for method, entry in design_tables[(test, design)].summary.items()}
  lead = design_tables[(test, args.states[0])]
  return results_md.TestTable(distribution_text(evaluation.test_distance(args, test)), summary,
                          lead.comparisons, lead.references)


def _reference_lines(table: results_md.TestTable) -> dict[str, float]:
  """Shoot rates of the reference policies in the main test, for the curves' plot."""
  return {f"{name} (main test)": entry[stats.SHOOT_RATE]["mean"]
          for name, entry in (table.references or {}).items()
          if entry[stats.SHOOT_RATE]["mean"] is not None}
