"""results.md: our figures (mean [95% CI], from `stats.summarise`) beside the
paper's Table 1, and what the numbers alone say: whether the paper's ordering
is reproduced, whether ``learn`` is best or tied (paired differences from
`results_json.comparisons`), what ``learn`` gains over ``scratch`` and whether
the paper's ``learn`` row is beaten. Written atomically."""

from __future__ import annotations

import dataclasses
import itertools
import os
import pathlib
from collections.abc import Mapping
from collections.abc import Sequence
from typing import Any

from mjsoccer import atomic
from mjsoccer import stats
from mjsoccer.learners import coordination
from mjsoccer.training.results_json import ABLATION
from mjsoccer.training.results_json import METRIC_DEFINITIONS
from mjsoccer.training.results_json import PAPER_TABLE_1
from mjsoccer.training.results_json import REFERENCE
from mjsoccer.training.results_json import check_summary

PAPER_LABELS = {"only_qg": "only Q^g", "sum": "simple sum",
                "switch": "switching", "learn": "learning",
                "scratch": "ablation: learning from zeros"}
METHOD_ORDER = tuple(coordination.COORDINATIONS)  # The registry's order: the paper's first.
METRIC_NAMES = {stats.SHOOT_RATE: "shoot rate (%)",
                stats.COLLISIONS_PER_STEP: "collisions / step",
                stats.STEPS_TO_SHOOT: "steps to shoot"}
METRIC_PLAIN = {stats.SHOOT_RATE: "shoot rate",
                stats.COLLISIONS_PER_STEP: "collisions per step",
                stats.STEPS_TO_SHOOT: "steps to shoot"}
NO_VALUE = "—"
SECONDS_PER_MINUTE = 60.0
SMALL_RATIO = 1e-3  # below this, ratios are written in scientific notation


# Files.



# Formatting.

def format_value(metric: str, value: float | None) -> str:
  """A metric's value as the reports write it (collisions to 4 places)."""
  if value is None:
    return NO_VALUE
  if metric == stats.COLLISIONS_PER_STEP:
    return f"{value:.2e}" if 0 < abs(value) < SMALL_RATIO else f"{value:.4f}"
  return f"{value:.1f}"


def _format_difference(metric: str, value: float | None) -> str:
  if value is None:
    return NO_VALUE
  if metric != stats.COLLISIONS_PER_STEP and round(value, 1) == 0:
    value = 0.0  # Neither "-0.0" nor "+0.0" for a zero.
  if metric == stats.COLLISIONS_PER_STEP:
    return (f"{value:+.2e}" if 0 < abs(value) < SMALL_RATIO
            else f"{value:+.4f}")
  unit = " points" if metric == stats.SHOOT_RATE else " steps"
  return f"{value:+.1f}{unit}" if value else f"0.0{unit}"


def format_interval(metric: str, ci95: Sequence[float | None],
                    signed: bool = False) -> str:
  """``[low, high]`` as the reports write it; empty without an interval."""
  low, high = ci95
  if low is None or high is None:
    return ""
  if signed:
    text = [_format_difference(metric, v).split(" ")[0] for v in (low, high)]
  else:
    text = [format_value(metric, v) for v in (low, high)]
  return f"[{text[0]}, {text[1]}]"


def _with_unit(metric: str, text: str) -> str:
  return f"{text}%" if metric == stats.SHOOT_RATE and text != NO_VALUE else text


def _mean_and_ci(metric: str, entry: Mapping[str, Any]) -> str:
  mean = entry[metric]["mean"]
  if mean is None:
    return f"{NO_VALUE} (no goal)"
  interval = format_interval(metric, entry[metric]["ci95"])
  return f"{format_value(metric, mean)} {interval}".strip()


def _metric_title(metric: str) -> str:
  return METRIC_PLAIN[metric].capitalize()


def _format_duration(seconds: float) -> str:
  if seconds < SECONDS_PER_MINUTE:
    return f"{seconds:.1f} s"
  return f"{seconds / SECONDS_PER_MINUTE:.1f} min"


def _ordered_methods(names) -> list[str]:
  known = [m for m in METHOD_ORDER if m in names]
  return known + sorted(m for m in names if m not in METHOD_ORDER)


def _score(metric: str, value: float) -> float:
  """Larger is better."""
  return value if stats.HIGHER_IS_BETTER[metric] else -value


# Table.

def _table(summary: Mapping[str, Mapping[str, Any]]) -> list[str]:
  header = ["method"]
  for metric in stats.METRICS:
    header += [f"{METRIC_NAMES[metric]}, ours", "paper"]
  lines = ["| " + " | ".join(header) + " |",
           "|" + "---|" * len(header)]
  for method in _ordered_methods(summary):
    label = f"`{method}` ({PAPER_LABELS[method]})" if method in PAPER_LABELS \
        else f"`{method}`"
    row = [label]
    paper = PAPER_TABLE_1.get(method)
    for i, metric in enumerate(stats.METRICS):
      row.append(_mean_and_ci(metric, summary[method]))
      row.append(format_value(metric, paper[i]) if paper else NO_VALUE)
    lines.append("| " + " | ".join(row) + " |")
  return lines


def _per_seed_table(summary: Mapping[str, Mapping[str, Any]]) -> list[str]:
  lines = ["| method | seed | " + " | ".join(METRIC_NAMES[m] for m in
                                             stats.METRICS) + " |",
           "|---|---|" + "---|" * len(stats.METRICS)]
  for method in _ordered_methods(summary):
    for seed, values in summary[method].get("per_seed", {}).items():
      cells = [format_value(m, values[m]) for m in stats.METRICS]
      lines.append(f"| `{method}` | {seed} | " + " | ".join(cells) + " |")
  return lines


# Discussion (a): the paper's ordering.

def _tiers(values: Mapping[str, float], metric: str) -> list[list[str]]:
  """Methods best first, grouped where values are equal."""
  ordered = sorted(values, key=lambda m: (-_score(metric, values[m]),
                                         m != REFERENCE))
  tiers: list[list[str]] = []
  for method in ordered:
    if tiers and values[tiers[-1][0]] == values[method]:
      tiers[-1].append(method)
    else:
      tiers.append([method])
  return tiers


def _ordering_text(tiers: list[list[str]], metric: str,
                   values: Mapping[str, float] | None = None) -> str:
  relation = " > " if stats.HIGHER_IS_BETTER[metric] else " < "
  def name(m):
    if values is None:
      return m
    return f"{m} ({_with_unit(metric, format_value(metric, values[m]))})"
  return relation.join(" = ".join(name(m) for m in tier) for tier in tiers)


def paper_ordering(metric: str,
                   methods: Sequence[str] = tuple(PAPER_TABLE_1)) -> str:
  """The paper's Table 1 ordering of `methods` on `metric`, best first."""
  column = stats.METRICS.index(metric)
  values = {m: PAPER_TABLE_1[m][column] for m in methods}
  return _ordering_text(_tiers(values, metric), metric)


def _sign(x: float) -> int:
  return (x > 0) - (x < 0)


def _paired(comparisons_: Mapping[str, Any] | None, a: str, b: str,
            metric: str) -> dict[str, Any] | None:
  """The paired comparison of a and b (either way round), as a - b."""
  if not comparisons_:
    return None
  reference, versus = comparisons_["reference"], comparisons_["versus"]
  if a == reference and b in versus:
    return versus[b][metric]
  if b == reference and a in versus:
    entry = versus[a][metric]
    flip = lambda v: None if v is None else -v
    low, high = entry["ci95"]
    return {"difference": flip(entry["difference"]),
            "ci95": [flip(high), flip(low)]}
  return None


def _pair_verdict(metric: str, a: str, b: str, ours: Mapping[str, float],
                  paper: Mapping[str, float],
                  comparisons_) -> tuple[bool, str | None]:
  """Whether our a-b ordering agrees with the paper's, and what to say."""
  paper_sign = _sign(_score(metric, paper[a]) - _score(metric, paper[b]))
  our_sign = _sign(_score(metric, ours[a]) - _score(metric, ours[b]))
  if paper_sign == our_sign:
    return True, None
  if paper_sign == 0:  # the paper's tie holds if our paired CI includes 0
    paired = _paired(comparisons_, a, b, metric)
    if paired and _outcome(metric, paired) == "tied":
      return True, (f"{a} and {b}, equal in the paper, differ by "
                    f"{_difference_text(metric, paired)} in our paired "
                    "comparison, a tie")
  pair = lambda values: _ordering_text(
      _tiers({a: values[a], b: values[b]}, metric), metric, values)
  return False, f"the paper has {pair(paper)}, we measured {pair(ours)}"


def _ordering_line(metric: str, summary, comparisons_) -> str:
  column = stats.METRICS.index(metric)
  common = [m for m in PAPER_TABLE_1 if m in summary]
  ours = {m: summary[m][metric]["mean"] for m in common
          if summary[m][metric]["mean"] is not None}
  undefined = [m for m in common if m not in ours]
  title = _metric_title(metric)
  if len(ours) < 2:
    return (f"- {title}: fewer than two of the paper's methods have a "
            "value, so there is no ordering to compare.")
  paper = {m: PAPER_TABLE_1[m][column] for m in ours}
  verdicts = [_pair_verdict(metric, a, b, ours, paper, comparisons_)
              for a, b in itertools.combinations(ours, 2)]
  disagree = [note for agrees, note in verdicts if not agrees]
  tie_notes = [note for agrees, note in verdicts if agrees and note]
  text = (f"- {title}: we measured "
          f"{_ordering_text(_tiers(ours, metric), metric, ours)}; the paper "
          f"has {_ordering_text(_tiers(paper, metric), metric, paper)}. ")
  if disagree:
    agree = len(verdicts) - len(disagree)
    text += (("The paper's ordering is not reproduced: " if not agree else
              f"The paper's ordering is reproduced only in part: {agree} of its "
              f"{len(verdicts)} pairwise orderings agree, and ")
             + f"{len(disagree)} {'does' if len(disagree) == 1 else 'do'} not: "
             + "; ".join(disagree) + ".")
  else:
    text += "The paper's ordering is reproduced."
  if tie_notes:
    joined = "; ".join(tie_notes)
    text += f" {joined[0].upper()}{joined[1:]}."
  if undefined:
    text += (f" Left out: {', '.join(undefined)} (no goal, so no steps to "
             "shoot).")
  return text


def _ordering_section(summary, comparisons_) -> list[str]:
  return ["### (a) Is the paper's ordering reproduced?", "",
          *(_ordering_line(m, summary, comparisons_) for m in stats.METRICS),
          "", "These orderings compare point estimates; (b) says which "
          f"differences from `{REFERENCE}` the paired 95% intervals "
          "resolve."]


# Discussion (b) and (c): paired comparisons.

def _difference_text(metric: str, entry: Mapping[str, Any]) -> str:
  return (f"{_format_difference(metric, entry['difference'])} "
          f"{format_interval(metric, entry['ci95'], signed=True)}").strip()


def _outcome(metric: str, entry: Mapping[str, Any]) -> str:
  """"better", "worse", "tied" or "undefined", from the interval itself."""
  return stats.PairedDifference.from_dict(metric, entry).outcome


def _best_section(summary, comparisons_) -> list[str]:
  lines = [f"### (b) Is `{REFERENCE}` best or tied?", ""]
  versus = (comparisons_ or {}).get("versus", {})
  if (comparisons_ or {}).get("reference") != REFERENCE or not versus:
    return lines + [f"`{REFERENCE}` was not compared with other methods."]
  lines.append(f"Paired differences `{REFERENCE}` minus each other method, "
               "mean [95% CI]; tied means the interval includes 0.")
  lines.append("")
  for metric in stats.METRICS:
    groups: dict[str, list[str]] = {"better": [], "tied": [], "worse": [],
                                    "undefined": []}
    for other, by_metric in versus.items():
      entry = by_metric[metric]
      groups[_outcome(metric, entry)].append(
          f"{other} ({_difference_text(metric, entry)})")
    if groups["worse"]:
      verdict = f"`{REFERENCE}` is not best"
    elif groups["tied"]:
      verdict = f"`{REFERENCE}` is best or tied (no method is better)"
    elif groups["better"]:
      verdict = f"`{REFERENCE}` is best"
    else:
      verdict = f"`{REFERENCE}` cannot be ranked"
    parts = [f"{label} {', '.join(groups[key])}" for key, label in
             (("better", "better than"), ("tied", "tied with"),
              ("worse", "worse than"), ("undefined", "undefined against"))
             if groups[key]]
    lines.append(f"- {_metric_title(metric)}: {verdict}: "
                 + "; ".join(parts) + ".")
  return lines


def _scratch_section(summary, comparisons_) -> list[str]:
  lines = [f"### (c) `{REFERENCE}` vs `{ABLATION}`: what the prior knowledge "
           "buys", ""]
  versus = (comparisons_ or {}).get("versus", {})
  if ABLATION not in versus or REFERENCE not in summary:
    return lines + [f"`{ABLATION}` was not compared with `{REFERENCE}`."]
  lines.append(f"`{ABLATION}` learns on the same combined state space for the "
               f"same number of steps as `{REFERENCE}`, but from zeros "
               "instead of Q^g + Q^r (eq. 12).")
  lines.append("")
  gains, losses = [], []
  for metric in stats.METRICS:
    entry = versus[ABLATION][metric]
    ours = summary[REFERENCE][metric]["mean"]
    theirs = summary.get(ABLATION, {}).get(metric, {}).get("mean")
    means = (f"{_with_unit(metric, format_value(metric, ours))} vs "
             f"{_with_unit(metric, format_value(metric, theirs))}")
    outcome = _outcome(metric, entry)
    if outcome == "better":
      verdict = "the prior knowledge helps"
      gains.append(METRIC_PLAIN[metric])
    elif outcome == "worse":
      verdict = "the prior knowledge hurts"
      losses.append(METRIC_PLAIN[metric])
    elif outcome == "tied":
      verdict = "no difference resolved"
    else:
      verdict = "cannot be compared"
    lines.append(f"- {_metric_title(metric)}: we measured {means}, a paired "
                 f"difference of {_difference_text(metric, entry)}: "
                 f"{verdict}.")
  lines.append("")
  if gains or losses:
    lines.append("In short, starting from Q^g + Q^r "
                 + (f"bought an improvement in {' and '.join(gains)}" if gains
                    else "bought no resolved improvement")
                 + (f" and cost a worse {' and '.join(losses)}" if losses
                    else "")
                 + ".")
  else:
    lines.append("In short, we measured no resolved difference between "
                 "learning from Q^g + Q^r and learning from zeros.")
  return lines


# Discussion (d): the paper's learn row.

def _paper_learn_section(summary) -> list[str]:
  lines = [f"### (d) Our `{REFERENCE}` vs the paper's learning row", ""]
  if REFERENCE not in summary:
    return lines + [f"`{REFERENCE}` was not evaluated."]
  for column, metric in enumerate(stats.METRICS):
    paper = PAPER_TABLE_1[REFERENCE][column]
    entry = summary[REFERENCE][metric]
    mean, (low, high) = entry["mean"], entry["ci95"]
    paper_text = _with_unit(metric, format_value(metric, paper))
    title = _metric_title(metric)
    if mean is None:
      lines.append(f"- {title}: undefined in our runs (no goal), so the "
                   f"paper's {paper_text} is not beaten.")
      continue
    ours = f"{_with_unit(metric, format_value(metric, mean))}"
    if low is not None:
      ours += f" {format_interval(metric, entry['ci95'])}"
    better = _score(metric, mean) > _score(metric, paper)
    if _score(metric, mean) == _score(metric, paper):
      verdict = "matched"
    elif better:
      verdict = "beaten"
    else:
      verdict = "not beaten"
    if low is None:
      where = ""
    elif low <= paper <= high:
      where = ", and the paper's figure lies within our 95% interval"
    else:
      whole = "better" if (_score(metric, low) > _score(metric, paper)) else \
          "worse"
      where = f", and our whole 95% interval is {whole} than the paper's figure"
    lines.append(f"- {title}: we measured {ours} against the paper's "
                 f"{paper_text}: {verdict}{where}.")
  return lines


# results.md.

REFERENCE_LABELS = {
    "ground_truth": "ground-truth controller: true poses, every step, ignores the enemy",
    "state": "hand-written on S^g with an orbit and a 2-value memory",
    "state_stochastic": "the orbit's stochastic shadow: memoryless, each S^g state's action "
                        "drawn from the orbit's frequencies there (the memoryless ceiling)",
    "state_memoryless": "hand-written pure S^g table (what a greedy Q-table can express)",
    "teacher": "the taught designs' teacher: PPO on the true poses, in simulation only, each "
               "seed's own, sampling; ignores the enemy"}


def reference_label(name: str) -> str:
  """What a reference row is; ``state@<design>`` is the orbit read through a design."""
  base, _, design = name.partition("@")
  if design and base == "state":
    return (f"the orbit policy as a deterministic table on {design}'s states: each state's "
            "most frequent orbit action in its won fitting trials (the design's ceiling proxy)")
  return REFERENCE_LABELS.get(name, name)


@dataclasses.dataclass(frozen=True)
class TestTable:
  """One Table 1 of a run: its trials' start distribution and figures.

  ``references`` summarises the hand-written reference policies on the same
  trials (one "seed" each), or is None.
  """
  distribution: str  # e.g. "random starts anywhere on the field"
  summary: Mapping[str, Mapping[str, Any]]
  comparisons: Mapping[str, Any] | None = None
  references: Mapping[str, Mapping[str, Any]] | None = None


def _reference_table(references: Mapping[str, Mapping[str, Any]]) -> list[str]:
  lines = ["| reference policy | " + " | ".join(METRIC_NAMES[m] for m in stats.METRICS) + " |",
           "|---|" + "---|" * len(stats.METRICS)]
  for name, entry in references.items():
    label = f"`{name}` ({reference_label(name)})"
    lines.append(f"| {label} | " + " | ".join(_mean_and_ci(m, entry) for m in stats.METRICS)
                 + " |")
  return lines


def _table_section(title: str, table: TestTable) -> list[str]:
  lines = [f"## {title}", "", f"Trials: {table.distribution}.",
           "Ours: mean [95% CI]. Paper: Asada et al. 1994, Table 1.", "",
           *_table(table.summary), ""]
  if table.references:
    if "teacher" in table.references:
      lead = ("Reference policies on the same trials: the hand-written ones, no learning, one "
              "run each (the interval covers placements only); `teacher`, learned, one per "
              "seed, reads the true poses: a reference, not a robot policy:")
    else:
      lead = ("Reference policies, no learning, on the same trials (one run each; the "
              "interval covers placements only):")
    lines += [lead, "", *_reference_table(table.references), ""]
  return lines


SMOKE_MAX_TRIALS = 30
"""A run with fewer test trials per seed than this resolves none of the paper's
claims: results.md says so in a banner and draws no verdicts."""


def smoke_banner(args: Mapping[str, Any]) -> list[str]:
  """The banner of a run too small to resolve its claims (none otherwise)."""
  trials = args.get("eval_trials")
  quick = args.get("preset") == "quick"
  if not quick and (trials is None or trials >= SMOKE_MAX_TRIALS):
    return []
  seeds = len(args.get("seeds", ()))
  size = f"{trials} test trial{'s' if trials != 1 else ''} per seed and {seeds} seed" + (
      "s" if seeds != 1 else "")
  return [f"> **A smoke run** ({'the quick preset: ' if quick else ''}{size}). That is too "
          "few to resolve any of the paper's claims: this file shows that the pipeline runs "
          "from training to report, and no verdict is drawn from its numbers. The "
          "reproduction is the default run, `python -m mjsoccer.train`.", ""]


def _discussion(summary, comparisons_, smoke: bool) -> list[str]:
  if smoke:
    return ["No verdicts: a smoke run (see the banner at the top).", ""]
  return [*_ordering_section(summary, comparisons_), "",
          *_best_section(summary, comparisons_), "",
          *_scratch_section(summary, comparisons_), "",
          *_paper_learn_section(summary), ""]


def render_results_md(summary: Mapping[str, Mapping[str, Any]],
                      comparisons: Mapping[str, Any] | None, *,
                      args: Mapping[str, Any], wall_time_s: float,
                      notes: Sequence[str], invocations: int = 1,
                      distribution: str | None = None,
                      recordings: Mapping[str, Sequence[Mapping[str, Any]]] | None = None,
                      references: Mapping[str, Mapping[str, Any]] | None = None,
                      extra_tables: Sequence[TestTable] = (),
                      sections: Sequence[str] = ()) -> str:
  """The text of results.md (see `write_results_md`).

  ``summary`` and ``comparisons`` are the main test's Table 1; each of
  ``extra_tables`` (another start distribution) gets its own table and
  discussion of the paper's claims. ``sections``: lines of further sections
  (the scale report), after the tables.
  """
  check_summary(summary)
  counts = sorted({(e["n_trials"], e["n_seeds"]) for e in summary.values()})
  count_text = "; ".join(f"{n} trials over {m} training seed"
                         f"{'s' if m != 1 else ''}" for n, m in counts)
  boot = sorted({(e.get("n_bootstrap"), e.get("bootstrap_seed"))
                 for e in summary.values()}, key=str)
  main = TestTable(distribution or "as in the notes", summary, comparisons, references)
  banner = smoke_banner(args)
  lines = ["# Results: coordinating shooting and avoiding (Table 1)", "", *banner,
           f"Each method was evaluated on the same initial placements "
           f"({count_text}); the run took {_format_duration(wall_time_s)}"
           + (f" over {invocations} invocations (it was resumed; wall_time.json lists "
              "each)" if invocations > 1 else "") + ".", ""]
  if extra_tables:
    lines += ["Tables in this file: the main test (" + main.distribution + ")"
              + "".join(f"; then {t.distribution}" for t in extra_tables) + ".", ""]
  lines += [*_table_section("Table 1, ours beside the paper's", main),
            "## How the intervals were computed", "",
            METRIC_DEFINITIONS, "", stats.INTERVALS_PARAGRAPH, ""]
  for n_bootstrap, seed in boot:
    if n_bootstrap is not None:
      lines.append(f"We drew B = {n_bootstrap} resamples with bootstrap seed "
                   f"{seed}.")
  single = [m for m in _ordered_methods(summary)
            if summary[m]["n_seeds"] == 1]
  if single:
    own = "its" if len(single) == 1 else "their"
    lines.append(f"{', '.join(single)} had a single training seed, so "
                 f"{own} intervals cover placements only, not the spread "
                 "between training runs.")
  lines += ["", "## Discussion", "", *_discussion(summary, comparisons, bool(banner))]
  for table in extra_tables:
    check_summary(table.summary)
    lines += [*_table_section(f"Table 1 again, from {table.distribution}", table),
              "### Discussion of this table", "",
              *_discussion(table.summary, table.comparisons, bool(banner))]
  lines += list(sections)
  lines += _recordings_section(recordings or {})
  lines += ["## Notes: how this run differs from the paper", ""]
  lines += [f"- {note}" for note in notes] or ["- None recorded."]
  lines += ["", "## Per-seed figures", "", *_per_seed_table(summary), "",
            "## Arguments", ""]
  lines += [f"- `{key}`: `{value}`" for key, value in args.items()]
  return "\n".join(lines) + "\n"


def _recordings_section(recordings: Mapping[str, Sequence[Mapping[str, Any]]]) -> list[str]:
  """Each method's recorded goal and failure: caption, files and frame strip."""
  if not any(recordings.values()):
    return []
  lines = ["## What the robot saw: a goal and a failure of each method", "",
           "Recorded with the rendered camera from the test's own placements (the first "
           "seed's tables). Each strip: the field from above, and the robot's view with its "
           "segmentation, at six moments of the trial (left to right, then down). "
           "`python -m mjsoccer.replay FILE.rrd` opens a trial in Rerun.", ""]
  for method, entries in recordings.items():
    for entry in entries:
      if "missing" in entry:
        lines += [f"- `{method}`: {entry['missing']}.", ""]
        continue
      lines += [f"**{entry['caption']}** ([video]({entry['video']}), [replay]({entry['rrd']}))",
                "", f"![{entry['caption']}]({entry['strip']})", ""]
  return lines


def write_results_md(path: str | os.PathLike,
                     summary: Mapping[str, Mapping[str, Any]],
                     comparisons: Mapping[str, Any] | None, *,
                     args: Mapping[str, Any], wall_time_s: float,
                     notes: Sequence[str], **tables) -> pathlib.Path:
  """results.md: Table 1 ours vs the paper's, the intervals, a discussion
  (``tables``: `render_results_md`'s distribution, references, extra_tables, sections)."""
  text = render_results_md(summary, comparisons, args=args,
                           wall_time_s=wall_time_s, notes=notes, **tables)
  return atomic.write_bytes(path, text.encode())
