"""Learning from easy missions: promotions judge whole cohorts, not the trials that end first."""

from mjsoccer.training import curriculum as curriculum_lib
from mjsoccer.training.config import TrainArgs

ARGS = TrainArgs(mission_window=4, mission_threshold=0.5, mission_step=0.25)


def test_quick_successes_alone_do_not_promote():
  curriculum = curriculum_lib.Curriculum(0.35)
  for env in range(8):  # Envs 0-3 run the cohort; 4-7 start after it is full.
    assert curriculum.start(env, ARGS) == 0.35
  for env in (0, 4, 5, 6, 7):  # The quick successes end first ...
    curriculum.record(env, True, ARGS)
  assert curriculum.distance == 0.35  # ... but the cohort has not ended yet.
  for env in (1, 2, 3):
    curriculum.record(env, False, ARGS)
  assert curriculum.distance == 0.35  # 1 of 4 < 50 %: no promotion.


def test_a_cohort_at_the_threshold_promotes_and_a_new_cohort_starts():
  curriculum = curriculum_lib.Curriculum(0.35)
  for env in range(4):
    curriculum.start(env, ARGS)
  for env, success in zip(range(4), (True, False, True, False)):
    curriculum.record(env, success, ARGS)
  assert curriculum.distance == 0.6
  assert curriculum.start(9, ARGS) == 0.6 and curriculum.members == [9]


def test_the_curriculum_graduates_to_random_starts_and_survives_a_checkpoint():
  curriculum = curriculum_lib.Curriculum(1.9)
  for env in range(4):
    curriculum.start(env, ARGS)
  restored = curriculum_lib.Curriculum(**curriculum.state())
  for env in range(4):
    restored.record(env, True, ARGS)
  assert restored.distance is None
  assert restored.start(0, ARGS) is None
