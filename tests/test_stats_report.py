"""Tests of Table 1's metrics, their bootstrap intervals and the reports."""

import json
import pathlib
import time

import matplotlib.image
import numpy as np
import pytest

from mjsoccer import stats
from mjsoccer.stats import TrialResult
from mjsoccer.training import plots
from mjsoccer.training import results_json
from mjsoccer.training import results_md

METHODS = ("only_qg", "sum", "switch", "learn", "scratch")
TIME_LIMIT = 1000


def _trials(rng, success_rate, collision_rate, n_trials):
  """Random trials: goal with success_rate, collisions ~ steps * rate."""
  trials = []
  for _ in range(n_trials):
    success = bool(rng.random() < success_rate)
    steps = int(rng.integers(50, 400)) if success else TIME_LIMIT
    trials.append(TrialResult(success, steps,
                              int(rng.binomial(steps, collision_rate))))
  return trials


def _by_seed(seed, success_rate, collision_rate=0.01, n_seeds=3,
             n_trials=100):
  rng = np.random.default_rng(seed)
  return {s: _trials(rng, success_rate, collision_rate, n_trials)
          for s in range(n_seeds)}


def _width(entry):
  low, high = entry["ci95"]
  return high - low


# Metrics.

def test_metrics_of_hand_made_trials():
  trials = [TrialResult(True, 100, 1), TrialResult(False, 1000, 4),
            TrialResult(True, 200, 0)]
  metrics = stats.trial_metrics(trials)
  assert metrics["shoot_rate"] == pytest.approx(200 / 3)
  assert metrics["collisions_per_step"] == pytest.approx(5 / 1300)
  assert metrics["steps_to_shoot"] == pytest.approx(150)
  summary = stats.summarise({"learn": {7: trials}}, n_bootstrap=200)
  assert summary["learn"]["shoot_rate"]["mean"] == pytest.approx(200 / 3)
  assert summary["learn"]["n_trials"] == 3
  assert summary["learn"]["n_seeds"] == 1
  assert summary["learn"]["per_seed"]["7"] == metrics


def test_metrics_pool_seeds_as_ratio_estimators():
  by_seed = {0: [TrialResult(True, 10, 10)],
             1: [TrialResult(False, 90, 0), TrialResult(True, 30, 0)]}
  entry = stats.summarise({"m": by_seed}, n_bootstrap=10)["m"]
  assert entry["shoot_rate"]["mean"] == pytest.approx(200 / 3)
  assert entry["collisions_per_step"]["mean"] == pytest.approx(10 / 130)
  assert entry["steps_to_shoot"]["mean"] == pytest.approx(20)


@pytest.mark.parametrize("steps, collisions", [(0, 0), (10, 11), (10, -1)])
def test_trial_result_rejects_impossible_counts(steps, collisions):
  with pytest.raises(ValueError, match="collisions|steps"):
    TrialResult(True, steps, collisions)


def test_steps_to_shoot_is_none_without_success():
  by_seed = {0: [TrialResult(False, TIME_LIMIT, 3)] * 5,
             1: [TrialResult(False, TIME_LIMIT, 0)] * 5}
  entry = stats.summarise({"only_qg": by_seed}, n_bootstrap=100)["only_qg"]
  assert entry["steps_to_shoot"] == {"mean": None, "ci95": [None, None]}
  assert entry["shoot_rate"] == {"mean": 0.0, "ci95": [0.0, 0.0]}
  assert entry["per_seed"]["0"]["steps_to_shoot"] is None
  json.dumps(entry, allow_nan=False)


def test_steps_to_shoot_interval_skips_resamples_without_goal():
  # One goal in 20 trials: many resamples have none, the rest all say 100.
  trials = [TrialResult(True, 100, 0)] + [TrialResult(False, 500, 0)] * 19
  entry = stats.summarise({"m": {0: trials}}, n_bootstrap=500)["m"]
  assert entry["steps_to_shoot"] == {"mean": 100.0, "ci95": [100.0, 100.0]}


# Bootstrap intervals.

def test_interval_contains_mean_and_shrinks_with_more_trials():
  small = stats.summarise({"m": _by_seed(1, 0.4, n_trials=30)})["m"]
  large = stats.summarise({"m": _by_seed(1, 0.4, n_trials=1000)})["m"]
  for metric in stats.METRICS:
    for entry in (small, large):
      low, high = entry[metric]["ci95"]
      assert low <= entry[metric]["mean"] <= high, metric
    assert _width(large[metric]) < 0.5 * _width(small[metric]), metric


def test_bootstrap_is_reproducible_with_a_seed():
  trials = {"learn": _by_seed(2, 0.5), "sum": _by_seed(3, 0.3)}
  first = stats.summarise(trials, n_bootstrap=300, seed=5)
  assert stats.summarise(trials, n_bootstrap=300, seed=5) == first
  other = stats.summarise(trials, n_bootstrap=300, seed=6)
  assert other["learn"]["shoot_rate"]["ci95"] != \
      first["learn"]["shoot_rate"]["ci95"]


def _naive_two_level_interval(by_seed, n_bootstrap, seed):
  """A slow, loop-by-loop reference of the cluster bootstrap (shoot rate)."""
  rng = np.random.default_rng(seed)
  seeds = list(by_seed)
  rates = []
  for _ in range(n_bootstrap):
    pooled = []
    for s in rng.choice(seeds, size=len(seeds)):
      trials = by_seed[s]
      pooled += [trials[i].success for i in
                 rng.integers(0, len(trials), len(trials))]
    rates.append(100 * np.mean(pooled))
  return np.percentile(rates, [2.5, 97.5])


@pytest.mark.parametrize("trials_per_seed", [(60,), (60, 60, 60, 60),
                                             (20, 150, 60)])
def test_interval_agrees_with_a_naive_two_level_bootstrap(trials_per_seed):
  by_seed = {s: _trials(np.random.default_rng(s), 0.2 + 0.2 * s, 0.01, n)
             for s, n in enumerate(trials_per_seed)}
  entry = stats.summarise({"m": by_seed}, n_bootstrap=4000, seed=0)["m"]
  reference = _naive_two_level_interval(by_seed, 4000, seed=11)
  width = reference[1] - reference[0]
  np.testing.assert_allclose(entry["shoot_rate"]["ci95"], reference,
                             atol=0.12 * width)


def test_resampling_seeds_widens_the_interval_when_seeds_differ():
  rng = np.random.default_rng(0)
  by_seed = {s: _trials(rng, rate, 0.01, 100)
             for s, rate in enumerate((0.05, 0.95, 0.05, 0.95))}
  pooled = {0: [t for trials in by_seed.values() for t in trials]}
  two_level = stats.summarise({"m": by_seed})["m"]["shoot_rate"]
  one_level = stats.summarise({"m": pooled})["m"]["shoot_rate"]
  assert _width(one_level) < 12  # placements alone: about +-5 points
  assert _width(two_level) > 40  # most of the spread is between seeds


def test_summarise_is_fast():
  trials = {m: _by_seed(i, 0.4) for i, m in enumerate(METHODS)}
  start = time.perf_counter()
  stats.summarise(trials, n_bootstrap=2000)
  assert time.perf_counter() - start < 2.0


def test_summarise_rejects_empty_input():
  with pytest.raises(ValueError, match="no methods"):
    stats.summarise({})
  with pytest.raises(ValueError, match="no trials"):
    stats.summarise({"learn": {0: []}})


def test_intervals_paragraph_is_the_module_docstring_paragraph():
  squash = lambda text: " ".join(text.split())
  assert squash(stats.INTERVALS_PARAGRAPH) in squash(stats.__doc__)


# Paired differences.

def test_paired_difference_with_itself_is_exactly_zero():
  trials = _by_seed(4, 0.4)
  for metric in stats.METRICS:
    difference = stats.paired_difference(trials, trials, metric,
                                         n_bootstrap=500)
    assert difference.difference == 0.0
    assert difference.ci95 == (0.0, 0.0)
    assert difference.outcome == "tied"


def test_paired_difference_resolves_a_clearly_better_method():
  good = _by_seed(5, 0.8, collision_rate=0.001)
  bad = _by_seed(6, 0.2, collision_rate=0.05)
  rate = stats.paired_difference(good, bad, "shoot_rate")
  assert rate.ci95[0] > 0 and rate.outcome == "better"
  assert rate.difference == pytest.approx(
      stats.trial_metrics(sum(good.values(), []))["shoot_rate"]
      - stats.trial_metrics(sum(bad.values(), []))["shoot_rate"])
  collisions = stats.paired_difference(good, bad, "collisions_per_step")
  assert collisions.ci95[1] < 0 and collisions.outcome == "better"
  assert stats.paired_difference(bad, good, "collisions_per_step").outcome \
      == "worse"


def test_paired_difference_is_tighter_than_unpaired_under_common_numbers():
  # b is a with a tenth of its goals lost: strongly correlated per trial.
  a = _by_seed(7, 0.5)
  b = {s: [TrialResult(False, TIME_LIMIT, t.collisions)
           if t.success and i % 10 == 0 else t for i, t in enumerate(trials)]
       for s, trials in a.items()}
  paired = stats.paired_difference(a, b, "shoot_rate")
  assert paired.ci95[0] > 0
  summary = stats.summarise({"a": a, "b": b})
  assert summary["a"]["shoot_rate"]["ci95"][0] < \
      summary["b"]["shoot_rate"]["ci95"][1]  # unpaired intervals overlap


def test_paired_difference_needs_the_same_placements():
  with pytest.raises(ValueError, match="same seeds"):
    stats.paired_difference(_by_seed(0, 0.5), _by_seed(0, 0.5, n_trials=9),
                            "shoot_rate")
  with pytest.raises(ValueError, match="unknown metric 'goals'"):
    stats.paired_difference(_by_seed(0, 0.5), _by_seed(0, 0.5), "goals")


# Reports from hand-made summaries.

_PAPER_LIKE = {"only_qg": (46.0, 0.0230, 290.0), "sum": (33.0, 0.0130, 230.0),
               "switch": (39.0, 0.0100, 410.0), "learn": (46.5, 0.0040, 130.0),
               "scratch": (20.0, 0.0100, 300.0)}


def _summary(values):
  summary = {}
  for method, row in values.items():
    entry = {metric: {"mean": v,
                      "ci95": [None, None] if v is None else [0.9 * v, 1.1 * v]}
             for metric, v in zip(stats.METRICS, row)}
    entry.update(n_trials=300, n_seeds=3, n_bootstrap=2000, bootstrap_seed=0,
                 per_seed={"0": dict(zip(stats.METRICS, row))})
    summary[method] = entry
  return summary


def _comparisons(summary, tied=(), worse=()):
  """learn minus others; `tied`/`worse` hold (other, metric) pairs."""
  versus = {}
  for other in summary:
    if other == "learn":
      continue
    versus[other] = {}
    for metric in stats.METRICS:
      ours, theirs = (summary[m][metric]["mean"] for m in ("learn", other))
      if ours is None or theirs is None:
        versus[other][metric] = {"difference": None, "ci95": [None, None],
                                 "outcome": "undefined"}
        continue
      d = ours - theirs
      sign = 1 if stats.HIGHER_IS_BETTER[metric] else -1
      if (other, metric) in tied:
        ci, outcome = [d - abs(d) - 1, d + abs(d) + 1], "tied"
      elif (other, metric) in worse:
        ci, outcome = sorted([-sign * 2.0, -sign * 1.0]), "worse"
      else:
        ci, outcome = sorted([sign * 1e-6, sign * 2.0 * max(abs(d), 1)]), \
            "better"
      versus[other][metric] = {"difference": d, "ci95": ci, "outcome": outcome}
  return {"reference": "learn", "n_bootstrap": 2000, "seed": 0,
          "versus": versus}


def _md(values, **comparison_options):
  summary = _summary(values)
  return results_md.render_results_md(
      summary, _comparisons(summary, **comparison_options),
      args={"n_seeds": 3}, wall_time_s=125.0,
      notes=["A step is 0.1 s of MuJoCo time."])


def _line(md, section, title):
  body = md.split(f"### ({section})")[1].split("###")[0]
  [line] = [row for row in body.splitlines() if row.startswith(f"- {title}")]
  return line


def test_md_table_has_the_papers_figures_and_ours():
  md = _md(_PAPER_LIKE, tied={("only_qg", "shoot_rate")})
  for row in results_json.PAPER_TABLE_1.values():
    for value in row:
      assert str(value) in md
  learn_row = [row for row in md.splitlines() if row.startswith("| `learn`")][0]
  assert "46.5 [41.9, 51.2]" in learn_row and "| 46.7 |" in learn_row
  assert "0.0040 [0.0036, 0.0044]" in learn_row and "| 0.0042 |" in learn_row
  scratch_row = [row for row in md.splitlines() if row.startswith("| `scratch`")][0]
  assert scratch_row.count(f"| {results_md.NO_VALUE} ") == 3
  assert stats.INTERVALS_PARAGRAPH in md
  assert "- A step is 0.1 s of MuJoCo time." in md
  assert "2.1 min" in md


def test_paper_orderings():
  assert results_md.paper_ordering("shoot_rate") == "learn = only_qg > switch > sum"
  assert results_md.paper_ordering("collisions_per_step") == \
      "learn < switch < sum < only_qg"
  assert results_md.paper_ordering("steps_to_shoot") == \
      "learn < sum < only_qg < switch"


def test_md_says_the_ordering_is_reproduced_when_it_is():
  md = _md(_PAPER_LIKE, tied={("only_qg", "shoot_rate")})
  for title in ("Shoot rate", "Collisions per step", "Steps to shoot"):
    line = _line(md, "a", title)
    assert "The paper's ordering is reproduced." in line, line
  assert "learn (46.5%) > only_qg (46.0%) > switch (39.0%) > sum (33.0%)" \
      in _line(md, "a", "Shoot rate")


def test_md_says_the_ordering_is_not_reproduced_when_it_is_not():
  values = dict(_PAPER_LIKE, sum=(33.0, 0.0130, 500.0))  # sum slowest
  md = _md(values, tied={("only_qg", "shoot_rate")})
  steps = _line(md, "a", "Steps to shoot")
  assert "is reproduced only in part: 4 of its 6 pairwise orderings agree, and 2 do not" in steps
  assert "we measured only_qg (290.0) < sum (500.0)" in steps
  assert "we measured switch (410.0) < sum (500.0)" in steps
  assert "is reproduced." in _line(md, "a", "Collisions per step")


def test_md_paper_tie_needs_a_tie_in_the_paired_interval():
  tied = _line(_md(_PAPER_LIKE, tied={("only_qg", "shoot_rate")}), "a",
               "Shoot rate")
  assert "is reproduced" in tied and "a tie" in tied
  resolved = _line(_md(_PAPER_LIKE), "a", "Shoot rate")
  assert "is reproduced only in part: 5 of its 6" in resolved
  assert "the paper has learn (46.7%) = only_qg (46.7%)" in resolved


def test_md_says_whether_learn_is_best_or_tied():
  best = _md(_PAPER_LIKE)
  for title in ("Shoot rate", "Collisions per step", "Steps to shoot"):
    assert "`learn` is best:" in _line(best, "b", title)
  mixed = _md(_PAPER_LIKE, tied={("only_qg", "shoot_rate")},
              worse={("switch", "steps_to_shoot")})
  assert "is best or tied" in _line(mixed, "b", "Shoot rate")
  assert "tied with only_qg" in _line(mixed, "b", "Shoot rate")
  steps = _line(mixed, "b", "Steps to shoot")
  assert "`learn` is not best" in steps and "worse than switch" in steps


def test_md_says_what_the_prior_knowledge_buys():
  md = _md(_PAPER_LIKE, tied={("scratch", "collisions_per_step")},
           worse={("scratch", "steps_to_shoot")})
  assert "46.5% vs 20.0%" in _line(md, "c", "Shoot rate")
  assert "+26.5 points" in _line(md, "c", "Shoot rate")
  assert "the prior knowledge helps" in _line(md, "c", "Shoot rate")
  assert "no difference resolved" in _line(md, "c", "Collisions per step")
  assert "the prior knowledge hurts" in _line(md, "c", "Steps to shoot")
  no_scratch = {k: v for k, v in _PAPER_LIKE.items() if k != "scratch"}
  assert "`scratch` was not compared" in _md(no_scratch)


def test_md_says_whether_the_papers_learn_row_is_beaten():
  values = dict(_PAPER_LIKE, learn=(60.0, 0.0060, 128.0))
  md = _md(values)
  assert "beaten, and our whole 95% interval is better" in \
      _line(md, "d", "Shoot rate")
  assert "not beaten, and our whole 95% interval is worse" in \
      _line(md, "d", "Collisions per step")
  steps = _line(md, "d", "Steps to shoot")
  assert ": beaten, and the paper's figure lies within" in steps
  never = _md(dict(_PAPER_LIKE, learn=(0.0, 0.0060, None)))
  assert "undefined in our runs" in _line(never, "d", "Steps to shoot")
  assert "Left out: learn" in _line(never, "a", "Steps to shoot")
  assert "`learn` cannot be ranked" in _line(never, "b", "Steps to shoot")


# Files.

def test_results_files_from_real_trials(tmp_path):
  trials = {m: _by_seed(i, 0.2 + 0.1 * i) for i, m in enumerate(METHODS)}
  summary = stats.summarise(trials, n_bootstrap=500)
  compared = results_json.comparisons(trials, n_bootstrap=500)
  assert set(compared["versus"]) == {"only_qg", "sum", "switch", "scratch"}
  json_path = results_json.write_results_json(
      tmp_path / "results.json", summary,
      args={"out": tmp_path, "n_seeds": np.int64(3)},
      versions={"mujoco": "3.3.0"},
      extra={"wall_time_s": 12.5, "comparisons": compared})
  document = json.loads(json_path.read_text())
  assert document["format"] == "mjsoccer-results"
  assert list(document["methods"]) == list(METHODS)
  for entry in document["methods"].values():
    for metric in stats.METRICS:
      assert set(entry[metric]) == {"mean", "ci95"}
      assert len(entry[metric]["ci95"]) == 2
    assert entry["n_trials"] == 300 and entry["n_seeds"] == 3
  assert document["args"] == {"out": str(tmp_path), "n_seeds": 3}
  assert document["versions"] == {"mujoco": "3.3.0"}
  assert document["extra"]["comparisons"] == compared
  assert document["paper_table_1"]["learn"]["collisions_per_step"] == 0.0042

  md_path = results_md.write_results_md(tmp_path / "results.md", summary,
                                    compared, args={"n_seeds": 3},
                                    wall_time_s=3.0, notes=[])
  md = md_path.read_text()
  assert "### (b)" in md and "- None recorded." in md
  assert sorted(p.name for p in tmp_path.iterdir()) == ["results.json",
                                                        "results.md"]


def test_results_json_rejects_what_is_not_json(tmp_path):
  summary = stats.summarise({"learn": _by_seed(0, 0.5)}, n_bootstrap=10)
  with pytest.raises(TypeError, match="is not JSON"):
    results_json.write_results_json(tmp_path / "r.json", summary,
                              args={"x": object()}, versions={}, extra={})
  with pytest.raises(ValueError, match="lacks shoot_rate"):
    results_json.write_results_json(tmp_path / "r.json", {"learn": {}}, args={},
                              versions={}, extra={})
  assert list(tmp_path.iterdir()) == []  # no partial or temporary file


def test_comparisons_reject_unknown_methods():
  trials = {"learn": _by_seed(0, 0.5)}
  with pytest.raises(ValueError, match="unknown reference method 'best'"):
    results_json.comparisons(trials, reference="best")
  with pytest.raises(ValueError, match="unknown methods"):
    results_json.comparisons(trials, others=["sum"])


def _curve(rng, n_points, last_step, with_distance=False):
  steps = np.linspace(0, last_step, n_points).astype(int)
  return [{"step": int(s), "episodes": i,
           "shoot_rate": float(100 * s / last_step + rng.normal()),
           "collisions_per_step": None if i == 0 else float(rng.random() / 50),
           "mission_distance": (float(0.5 + i) if with_distance else None)}
          for i, s in enumerate(steps)]


def _assert_png(path):
  assert pathlib.Path(path).read_bytes()[:8] == plots.PNG_SIGNATURE
  image = matplotlib.image.imread(path)
  assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] > 100


@pytest.mark.slow
def test_plots_are_valid_pngs(tmp_path):
  rng = np.random.default_rng(0)
  curves = {name: {s: _curve(rng, 10 + s, 10_000 + 500 * s, name == "qg")
                   for s in range(3)}
            for name in ("qg", "qr", "learn", "scratch")}
  _assert_png(plots.plot_learning_curves(tmp_path / "learn.png", curves))
  _assert_png(plots.plot_behaviour_curves(tmp_path / "behaviours.png",
                                           curves))
  # Missing curves and a single point still give a picture.
  _assert_png(plots.plot_learning_curves(
      tmp_path / "sparse.png", {"learn": {0: curves["learn"][0][:1]}}))
  assert sorted(p.name for p in tmp_path.iterdir()) == [
      "behaviours.png", "learn.png", "sparse.png"]


class _RecordingAxis:
  def __init__(self):
    self.lines, self.bands = [], []

  def plot(self, x, y, **kwargs):
    self.lines.append((np.asarray(x), np.asarray(y)))

  def fill_between(self, x, low, high, **kwargs):
    self.bands.append((np.asarray(x), np.asarray(low), np.asarray(high)))


def test_curves_are_averaged_on_the_common_step_grid():
  by_seed = {0: [{"step": 0, "shoot_rate": 0.0},
                 {"step": 100, "shoot_rate": 100.0}],
             1: [{"step": 50, "shoot_rate": 10.0},
                 {"step": 150, "shoot_rate": 10.0}]}
  axis = _RecordingAxis()
  assert plots._draw_curve(axis, by_seed, "shoot_rate", "learn", "C0", "-")
  [(grid, mean)] = axis.lines
  [(_, low, high)] = axis.bands
  np.testing.assert_array_equal(grid, [50, 100])  # where both seeds have data
  np.testing.assert_allclose(mean, [30.0, 55.0])
  np.testing.assert_allclose(low, [10.0, 10.0])
  np.testing.assert_allclose(high, [50.0, 100.0])


def test_a_smoke_run_says_so_and_draws_no_verdicts():
  values = {m: (46.7, 0.05, 100.0) for m in ("learn", "sum", "switch", "only_qg")}
  summary = _summary(values)
  smoke = results_md.render_results_md(
      summary, _comparisons(summary), args={"preset": "quick", "eval_trials": 4, "seeds": [0]},
      wall_time_s=60.0, notes=[])
  assert smoke.splitlines()[2].startswith("> **A smoke run** (the quick preset: 4 test trials "
                                          "per seed and 1 seed)")
  assert "No verdicts: a smoke run" in smoke and "### (a)" not in smoke
  full = results_md.render_results_md(
      summary, _comparisons(summary), args={"eval_trials": 100, "seeds": [0, 1, 2]},
      wall_time_s=60.0, notes=[])
  assert "smoke run" not in full and "### (a)" in full


def test_a_zero_bound_is_written_without_a_sign():
  assert results_md.format_interval("shoot_rate", (-0.00001, 75.0), signed=True) == "[0.0, +75.0]"
