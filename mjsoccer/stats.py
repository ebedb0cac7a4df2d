"""The statistics of every result: Table 1's metrics with seed-and-trial
bootstrap intervals, Wilson intervals of one proportion, and the exact
McNemar and two-proportion tests of two methods on common trials.

At the bottom of the house: numpy and the standard library only.

A method is evaluated for each training seed on the same N initial
placements (common random numbers). The metrics, pooled over all trials of
all seeds, are those of Table 1 (section 7.1):

=======================  ===================================================
metric                   value
=======================  ===================================================
``shoot_rate``           % of trials that ended with a goal
``collisions_per_step``  total collision steps / total steps (ratio estimator)
``steps_to_shoot``       mean steps of the successful trials; None without one
=======================  ===================================================

How the intervals were computed
-------------------------------
95% confidence intervals are two-level (cluster) percentile bootstrap
intervals. Each of B resamples first draws training seeds with replacement,
as many as were trained, and then, within each drawn seed, draws that seed's
evaluation trials with replacement, as many as it has; the metric is
recomputed on the pooled resampled trials, and the interval runs from the
2.5th to the 97.5th percentile of the B values. Drawing seeds captures the
spread between training runs and drawing trials the spread between initial
placements; with a single training seed only the trials are drawn. Steps to
shoot is undefined in a resample without a goal, and such resamples are left
out of its interval. A difference between two methods is bootstrapped the
same way, drawing the same seeds and trial indices for both methods, which is
valid because every method is evaluated on the same initial placements
(common random numbers); two methods are tied on a metric when the 95%
interval of their difference includes 0. The bootstrap's random generator is
seeded, so the intervals are reproducible.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from collections.abc import Sequence
from typing import Any

import numpy as np

from mjsoccer.checks import check_choice

SHOOT_RATE = "shoot_rate"
COLLISIONS_PER_STEP = "collisions_per_step"
STEPS_TO_SHOOT = "steps_to_shoot"
METRICS = (SHOOT_RATE, COLLISIONS_PER_STEP, STEPS_TO_SHOOT)
HIGHER_IS_BETTER = {SHOOT_RATE: True, COLLISIONS_PER_STEP: False,
                    STEPS_TO_SHOOT: False}

Z_95 = 1.959963984540054  # Two-sided 95 % normal quantile.
DEFAULT_N_BOOTSTRAP = 2000
DEFAULT_BOOTSTRAP_SEED = 0
CI_PERCENTILES = (2.5, 97.5)  # a central 95% interval
PERCENT = 100.0
# Most gathered values held at once (4 columns x resamples x seeds x trials),
# about 32 MiB of float64; more resamples are drawn in chunks.
MAX_GATHERED_VALUES = 1 << 22

# The paragraph above, for results.md (a test keeps the two equal).
INTERVALS_PARAGRAPH = (
    "95% confidence intervals are two-level (cluster) percentile bootstrap "
    "intervals. Each of B resamples first draws training seeds with "
    "replacement, as many as were trained, and then, within each drawn seed, "
    "draws that seed's evaluation trials with replacement, as many as it "
    "has; the metric is recomputed on the pooled resampled trials, and the "
    "interval runs from the 2.5th to the 97.5th percentile of the B values. "
    "Drawing seeds captures the spread between training runs and drawing "
    "trials the spread between initial placements; with a single training "
    "seed only the trials are drawn. Steps to shoot is undefined in a "
    "resample without a goal, and such resamples are left out of its "
    "interval. A difference between two methods is bootstrapped the same "
    "way, drawing the same seeds and trial indices for both methods, which "
    "is valid because every method is evaluated on the same initial "
    "placements (common random numbers); two methods are tied on a metric "
    "when the 95% interval of their difference includes 0. The bootstrap's "
    "random generator is seeded, so the intervals are reproducible.")

# Rows of the gathered columns.
_SUCCESS, _STEPS, _COLLISIONS, _GOAL_STEPS = range(4)


@dataclasses.dataclass(frozen=True)
class TrialResult:
  """One evaluation trial of a method from one initial placement."""
  success: bool  # the ball entered the goal
  steps: int  # control steps the trial lasted: to the goal, else the limit
  collisions: int  # control steps in which robot and enemy touched

  def __post_init__(self):
    if self.steps < 1:
      raise ValueError(f"steps={self.steps!r}; a trial lasts at least one "
                       "control step")
    if not 0 <= self.collisions <= self.steps:
      raise ValueError(f"collisions={self.collisions!r} with steps="
                       f"{self.steps!r}; collisions count control steps, so "
                       "0 <= collisions <= steps")


# One method's evaluation: training seed -> its trials, placement by placement.
TrialsBySeed = Mapping[int, Sequence[TrialResult]]


@dataclasses.dataclass(frozen=True)
class PairedDifference:
  """metric(a) - metric(b) over the same trials, with its paired 95% CI."""
  metric: str
  difference: float | None  # None when either side is undefined
  ci95: tuple[float | None, float | None]

  @property
  def outcome(self) -> str:
    """"better", "worse" (a against b), "tied" or "undefined"."""
    low, high = self.ci95
    if self.difference is None or low is None or high is None:
      return "undefined"
    if low <= 0.0 <= high:
      return "tied"
    a_higher = low > 0.0
    return "better" if a_higher == HIGHER_IS_BETTER[self.metric] else "worse"

  def as_dict(self) -> dict[str, Any]:
    return {"difference": self.difference, "ci95": list(self.ci95),
            "outcome": self.outcome}

  @classmethod
  def from_dict(cls, metric: str, entry: Mapping[str, Any]) -> "PairedDifference":
    """The difference `as_dict` wrote (results.json's comparisons) of ``metric``."""
    return cls(metric, entry["difference"], tuple(entry["ci95"]))


@dataclasses.dataclass(frozen=True)
class _Trials:
  """One method's trials as padded (seed, trial) arrays."""
  seeds: tuple[int, ...]
  counts: np.ndarray  # (M,) trials of each seed
  # (4, M, max count): success, steps, collisions and steps if success.
  columns: np.ndarray


def trial_results(records: Sequence[Mapping[str, Any]]) -> list[TrialResult]:
  """Trials from their JSON records (``success``, ``steps``, ``collisions``)."""
  return [TrialResult(r["success"], r["steps"], r["collisions"]) for r in records]


def _check_metric(metric: str) -> None:
  check_choice("metric", metric, METRICS)


def _as_trials(trials_by_seed: TrialsBySeed, where: str) -> _Trials:
  if not trials_by_seed:
    raise ValueError(f"{where}: no seeds; evaluate at least one seed")
  seeds = tuple(sorted(trials_by_seed))
  counts = np.array([len(trials_by_seed[s]) for s in seeds], dtype=np.int64)
  if (counts == 0).any():
    empty = [s for s, n in zip(seeds, counts) if n == 0]
    raise ValueError(f"{where}: seeds {empty} have no trials; evaluate every "
                     "seed at least once")
  columns = np.zeros((4, len(seeds), counts.max()))
  for row, seed in enumerate(seeds):
    for col, trial in enumerate(trials_by_seed[seed]):
      if not isinstance(trial, TrialResult):
        raise TypeError(f"{where}, seed {seed}: got {type(trial).__name__}, "
                        "expected TrialResult")
      columns[:, row, col] = (trial.success, trial.steps, trial.collisions,
                              trial.steps if trial.success else 0)
  return _Trials(seeds, counts, columns)


def _metrics_from_sums(n_trials, sums) -> dict[str, np.ndarray]:
  """Table 1's metrics from pooled sums; NaN where undefined."""
  goals = sums[_SUCCESS]
  with np.errstate(divide="ignore", invalid="ignore"):
    return {
        SHOOT_RATE: PERCENT * goals / n_trials,
        COLLISIONS_PER_STEP: sums[_COLLISIONS] / sums[_STEPS],
        STEPS_TO_SHOOT: np.where(goals > 0, sums[_GOAL_STEPS] / goals, np.nan),
    }


def _point_metrics(trials: _Trials) -> dict[str, float]:
  sums = trials.columns.sum(axis=(1, 2))
  return {k: float(v) for k, v in
          _metrics_from_sums(trials.counts.sum(), sums).items()}


def _bootstrap_sums(trials: Sequence[_Trials], n_bootstrap: int,
                    seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
  """(trial counts (B,), sums (4, B)) per method, on shared resample indices."""
  if n_bootstrap < 1:
    raise ValueError(f"n_bootstrap={n_bootstrap!r}; use at least 1 resample")
  first = trials[0]
  n_seeds, width = first.columns.shape[1:]
  rng = np.random.default_rng(seed)
  chunk = max(1, MAX_GATHERED_VALUES // (4 * n_seeds * width))
  positions = np.arange(width)
  counts = [[] for _ in trials]
  sums = [[] for _ in trials]
  for start in range(0, n_bootstrap, chunk):
    size = min(chunk, n_bootstrap - start)
    seed_index = rng.integers(0, n_seeds, size=(size, n_seeds))  # level 1
    drawn_counts = first.counts[seed_index][..., None]  # (b, M, 1)
    uniform = rng.random((size, n_seeds, width))  # level 2
    trial_index = np.minimum((uniform * drawn_counts).astype(np.int64),
                             drawn_counts - 1)
    mask = positions < drawn_counts  # only a seed's own number of trials
    for i, method in enumerate(trials):
      gathered = method.columns[:, seed_index[..., None], trial_index]
      sums[i].append(np.where(mask, gathered, 0.0).sum(axis=(2, 3)))
      counts[i].append(mask.sum(axis=(1, 2)))
  return [(np.concatenate(c), np.concatenate(s, axis=1))
          for c, s in zip(counts, sums)]


def _interval(values: np.ndarray) -> list[float | None]:
  finite = values[np.isfinite(values)]
  if finite.size == 0:
    return [None, None]
  low, high = np.percentile(finite, CI_PERCENTILES)
  return [float(low), float(high)]


def _or_none(value: float) -> float | None:
  return None if not np.isfinite(value) else float(value)


def trial_metrics(trials: Sequence[TrialResult]) -> dict[str, float | None]:
  """Table 1's metrics over a flat list of trials."""
  point = _point_metrics(_as_trials({0: trials}, "trial_metrics"))
  return {k: _or_none(v) for k, v in point.items()}


def summarise(trials_by_method: Mapping[str, TrialsBySeed], *,
              n_bootstrap: int = DEFAULT_N_BOOTSTRAP,
              seed: int = DEFAULT_BOOTSTRAP_SEED) -> dict[str, dict[str, Any]]:
  """Per method: each metric's mean and 95% CI, counts and per-seed values.

  Returns plain JSON types: ``{method: {metric: {"mean", "ci95": [lo, hi]},
  "n_trials", "n_seeds", "n_bootstrap", "bootstrap_seed",
  "per_seed": {"<seed>": {metric: value}}}}``; an undefined value is None.
  Every method is resampled from a fresh generator seeded with `seed`, so
  methods with the same seeds and trial counts share resample indices.
  """
  if not trials_by_method:
    raise ValueError("no methods to summarise; pass {method: {seed: trials}}")
  summary = {}
  for method, by_seed in trials_by_method.items():
    trials = _as_trials(by_seed, f"method {method!r}")
    [(n_trials, sums)] = _bootstrap_sums([trials], n_bootstrap, seed)
    resampled = _metrics_from_sums(n_trials, sums)
    point = _point_metrics(trials)
    entry: dict[str, Any] = {
        metric: {"mean": _or_none(point[metric]),
                 "ci95": (_interval(resampled[metric])
                          if np.isfinite(point[metric]) else [None, None])}
        for metric in METRICS}
    entry.update(
        n_trials=int(trials.counts.sum()), n_seeds=len(trials.seeds),
        n_bootstrap=int(n_bootstrap), bootstrap_seed=int(seed),
        per_seed={str(s): trial_metrics(by_seed[s]) for s in trials.seeds})
    summary[method] = entry
  return summary


def paired_difference(trials_a: TrialsBySeed, trials_b: TrialsBySeed,
                      metric: str, *, n_bootstrap: int = DEFAULT_N_BOOTSTRAP,
                      seed: int = DEFAULT_BOOTSTRAP_SEED) -> PairedDifference:
  """metric(a) - metric(b), its CI from resampling the same trial indices.

  Trial i of seed s must come from the same initial placement for a and b
  (common random numbers), so both need the same seeds and trial counts.
  """
  _check_metric(metric)
  return paired_differences(trials_a, trials_b, n_bootstrap=n_bootstrap,
                            seed=seed)[metric]


def paired_differences(trials_a: TrialsBySeed, trials_b: TrialsBySeed, *,
                       n_bootstrap: int = DEFAULT_N_BOOTSTRAP,
                       seed: int = DEFAULT_BOOTSTRAP_SEED
                       ) -> dict[str, PairedDifference]:
  """`paired_difference` for every metric at once, on one set of resamples."""
  a = _as_trials(trials_a, "method a")
  b = _as_trials(trials_b, "method b")
  if a.seeds != b.seeds or not np.array_equal(a.counts, b.counts):
    raise ValueError(
        f"paired methods differ in seeds or trials per seed (a: "
        f"{dict(zip(a.seeds, a.counts.tolist()))}, b: "
        f"{dict(zip(b.seeds, b.counts.tolist()))}); evaluate both on the "
        "same seeds and placements")
  (n_a, sums_a), (n_b, sums_b) = _bootstrap_sums([a, b], n_bootstrap, seed)
  resampled_a = _metrics_from_sums(n_a, sums_a)
  resampled_b = _metrics_from_sums(n_b, sums_b)
  point_a, point_b = _point_metrics(a), _point_metrics(b)
  result = {}
  for metric in METRICS:
    difference = _or_none(point_a[metric] - point_b[metric])
    ci95 = (_interval(resampled_a[metric] - resampled_b[metric])
            if difference is not None else [None, None])
    result[metric] = PairedDifference(metric, difference, tuple(ci95))
  return result


# --- One proportion, and two on common trials ------------------------------

@dataclasses.dataclass(frozen=True)
class Interval:
  """A proportion with its Wilson 95 % interval."""

  successes: int
  trials: int
  rate: float
  low: float
  high: float

  def text(self) -> str:
    return (f"{self.successes}/{self.trials} = {100 * self.rate:.1f} % "
            f"[{100 * self.low:.1f}, {100 * self.high:.1f}]")


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> Interval:
  """Wilson score interval of a binomial proportion."""
  if trials < 1 or not 0 <= successes <= trials:
    raise ValueError(f"need 0 <= successes <= trials and trials >= 1; got "
                     f"{successes}/{trials}")
  p = successes / trials
  denominator = 1 + z * z / trials
  centre = (p + z * z / (2 * trials)) / denominator
  half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / (
      denominator)
  return Interval(successes, trials, p, max(0.0, centre - half),
                  min(1.0, centre + half))


def mcnemar_exact_p(only_a: int, only_b: int) -> float:
  """Two-sided exact McNemar p-value from the two discordant counts."""
  n = only_a + only_b
  if n == 0:
    return 1.0
  tail = sum(math.comb(n, i) for i in range(min(only_a, only_b) + 1)) / 2**n
  return min(1.0, 2 * tail)


def two_proportion_p(k1: int, n1: int, k2: int, n2: int) -> float:
  """Two-sided p-value of the pooled two-proportion z-test (unpaired)."""
  pooled = (k1 + k2) / (n1 + n2)
  spread = math.sqrt(pooled * (1 - pooled) * (1 / n1 + 1 / n2))
  if spread == 0:
    return 1.0
  z = abs(k1 / n1 - k2 / n2) / spread
  return math.erfc(z / math.sqrt(2))


def seed_interval(values: Sequence[float | None], bounds=(None, None)) -> dict:
  """Mean and Student-t 95% interval of per-seed values (None without two),
  clipped to ``bounds``; ``n`` counts the seeds with a value."""
  from scipy import stats as scipy_stats
  values = [float(v) for v in values if v is not None]
  if not values:
    return dict(mean=None, ci95=[None, None], n=0)
  mean = float(np.mean(values))
  if len(values) < 2:
    return dict(mean=mean, ci95=[None, None], n=1)
  half = float(scipy_stats.t.ppf(0.975, len(values) - 1) * np.std(values, ddof=1)
               / math.sqrt(len(values)))
  low, high = bounds
  return dict(mean=mean, ci95=[mean - half if low is None else max(low, mean - half),
                               mean + half if high is None else min(high, mean + half)],
              n=len(values))
