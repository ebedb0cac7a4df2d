"""The paper's five claims about Table 1, checked on hand-made tables."""

from mjsoccer.training import orderings


def _entry(shoot, collisions, steps):
  return {"shoot_rate": {"mean": shoot}, "collisions_per_step": {"mean": collisions},
          "steps_to_shoot": {"mean": steps}}


def _versus(shoot_ci, collision_ci, steps_ci):
  return {metric: {"difference": sum(ci) / 2, "ci95": list(ci)} for metric, ci in
          (("shoot_rate", shoot_ci), ("collisions_per_step", collision_ci),
           ("steps_to_shoot", steps_ci))}


def test_the_papers_own_table_holds_all_five():
  summary = {"only_qg": _entry(46.7, 0.0232, 286.9), "sum": _entry(33.2, 0.0129, 231.2),
             "switch": _entry(39.2, 0.0102, 414.4), "learn": _entry(46.7, 0.0042, 128.3)}
  better_or_tied = _versus((-1, 1), (-0.02, -0.01), (-200, -100))
  comparisons = {"reference": "learn", "versus": {
      "only_qg": better_or_tied, "sum": better_or_tied, "switch": better_or_tied,
      "scratch": _versus((2, 9), (-0.01, 0.01), (-20, 20))}}
  result = orderings.claims(summary, comparisons)
  assert result["held"] == 5 and all(result[c] for c in orderings.CLAIMS)


def test_a_worse_learn_and_other_extremes_break_the_claims():
  summary = {"only_qg": _entry(52.0, 0.062, 249), "sum": _entry(21.0, 0.086, 348),
             "switch": _entry(51.2, 0.062, 245), "learn": _entry(20.2, 0.086, 377)}
  worse = _versus((-40, -20), (0.01, 0.04), (50, 200))  # learn worse on every metric
  comparisons = {"reference": "learn", "versus": {"only_qg": worse, "scratch": worse}}
  result = orderings.claims(summary, comparisons)
  assert result == {"learn_best_or_tied": False, "learn_beats_scratch": False,
                    "only_qg_collides_most": False, "sum_shoots_least": False,
                    "switch_slowest": False, "held": 0}


def test_claims_that_cannot_be_decided_are_none():
  summary = {"only_qg": _entry(0.0, 0.09, None), "sum": _entry(0.0, 0.1, None),
             "switch": _entry(0.0, 0.09, None), "learn": _entry(0.0, 0.1, None)}
  undefined = {metric: {"difference": None, "ci95": [None, None]}
               for metric in ("shoot_rate", "collisions_per_step", "steps_to_shoot")}
  result = orderings.claims(summary, {"reference": "learn", "versus": {"scratch": undefined}})
  assert result["learn_best_or_tied"] is None and result["learn_beats_scratch"] is None
  assert result["switch_slowest"] is None  # no goal to time
  assert result["sum_shoots_least"] is True  # tied lowest at 0
