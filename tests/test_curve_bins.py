"""Behaviour-curve points count trials by the interval they started in."""

from mjsoccer.rollout.loop import TrialOutcome
from mjsoccer.training import curve_bins


def _outcome(success, steps):
  return TrialOutcome(success=success, steps=steps, collisions=0, collision_onsets=0,
                      decisions=1, contact_lengths=())


def test_a_point_waits_for_every_trial_started_in_its_interval():
  bins = curve_bins.StartBins(interval=100, num_envs=2)
  bins.start(0, step=0, mission_distance=0.35)
  bins.start(1, step=0, mission_distance=0.35)
  bins.end(0, _outcome(True, 10))  # The quick success ends first ...
  assert bins.points(150, shoot=True, avoid=False) == []  # ... and is not a point alone.
  bins.start(0, step=150, mission_distance=0.6)
  bins.end(1, _outcome(False, 200))  # The slow failure, started in the same interval.
  [point] = bins.points(250, shoot=True, avoid=False)
  assert point["step"] == 100 and point["trials"] == 2 and point["shoot_rate"] == 50.0
  assert point["mission_distance"] == 0.35
  assert bins.points(250, shoot=True, avoid=False) == []  # The second interval still runs.


def test_an_interval_with_a_trial_cut_by_the_end_gives_no_point_and_the_state_resumes():
  """Its ended trials are the quick ones (the goals): their rate alone would be 100 %."""
  bins = curve_bins.StartBins(interval=100, num_envs=3)
  bins.start(0, step=0, mission_distance=None)
  bins.start(1, step=20, mission_distance=None)
  bins.end(0, _outcome(False, 90))
  bins.start(0, step=120, mission_distance=None)
  bins.start(2, step=130, mission_distance=None)
  bins.end(1, _outcome(True, 150))
  bins.end(2, _outcome(True, 40))
  resumed = curve_bins.StartBins(100, 3, state=bins.state())
  resumed.abandon(0)  # Env 0's second trial is cut by the end of training.
  points = resumed.points(300, shoot=True, avoid=False, final=True)
  assert [(p["step"], p["trials"], p["shoot_rate"]) for p in points] == [(100, 2, 50.0)]


def test_a_faulted_trial_counts_in_no_point_but_keeps_its_interval():
  bins = curve_bins.StartBins(interval=100, num_envs=2)
  bins.start(0, step=0, mission_distance=None)
  bins.start(1, step=0, mission_distance=None)
  bins.abandon(0, cut=False)
  bins.end(1, _outcome(False, 100))
  [point] = bins.points(200, shoot=True, avoid=False)
  assert (point["trials"], point["shoot_rate"]) == (1, 0.0)


def test_a_short_budget_still_gets_ten_intervals():
  assert curve_bins.curve_interval(10_000, 300_000) == 10_000
  assert curve_bins.curve_interval(1_000, 3_000) == 300



def test_collisions_per_step_count_each_step_in_its_own_interval_and_resume():
  rates = curve_bins.StepRates(interval=100)
  rates.add(0, 64, 8)  # One control step of 64 simulations.
  rates.add(64, 64, 0)  # Still in [0, 100): a step is keyed by where it starts.
  rates.add(128, 64, 16)
  assert rates.points(150) == [dict(step=100, control_steps=128, collisions_per_step=8 / 128)]
  resumed = curve_bins.StepRates(100, state=rates.state())
  assert resumed.points(150) == []  # [100, 200) is not over.
  assert resumed.points(192, final=True) == [dict(step=192, control_steps=64,
                                                   collisions_per_step=0.25)]
