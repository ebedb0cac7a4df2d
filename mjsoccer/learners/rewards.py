"""What each learner is paid: (goal, collision) weights of a control step's events.

A control step has two events, the ball entering the goal and robot-enemy
contact; a learner's reward for the step is ``goal_weight * goal +
collision_weight * collision``. The paper's rewards themselves are
`mjsoccer.paper`'s; these are the ways the learners weigh them.
"""

from __future__ import annotations

from mjsoccer import paper

SHOOT = (paper.REWARD_GOAL, 0.0)
"""Q^g: 3 per goal (section 5.1)."""
AVOID = (0.0, paper.REWARD_COLLISION)
"""Q^r: -1 per collision step (section 5.2)."""
COMBINED = (paper.REWARD_GOAL, paper.REWARD_COLLISION)
"""Q^c (learn, scratch): both, as the shoot_avoid task pays them."""
COLLISION_COUNT = (0.0, -1.0)
"""The modular learners' (`mjsoccer.learners.modular`): a hold's undiscounted
return is minus its collision steps, and each module weighs the counts itself."""
ENEMY = (-paper.REWARD_GOAL, -paper.REWARD_COLLISION)
"""The learning enemy's: it is paid for contact and for the goals it prevents."""

REWARDS = {"shoot": SHOOT, "avoid": AVOID, "combined": COMBINED,
           "collision_count": COLLISION_COUNT, "enemy": ENEMY}
"""Each learner's weights by name (`mjsoccer.training.jobs`' ``rewards``)."""
TASK_REWARDS = {"shoot": SHOOT, "avoid": AVOID, "shoot_avoid": COMBINED}
"""Each task's own reward, as its dm_control task pays it (`mjsoccer.tasks`)."""

COST_PER_STEP = "step"
"""-1 for every control step with contact (the run's before the coordination
readings: a pin of 30 steps costs -30)."""
COST_PER_ONSET = "onset"
"""-1 for every contact that begins: a contact step after a step without one
(the run's default, chosen on the coordination readings)."""
COST_PER_HOLD = "hold"
"""-1 once for every held action that touched, at its first contact step."""
COLLISION_COSTS = (COST_PER_STEP, COST_PER_ONSET, COST_PER_HOLD)
"""What a collision costs a learner: the paper says -1 "when a collision
happens", which leaves open what one collision is (`paid_collisions`)."""


def paid_collisions(collision, in_contact, touched_in_hold, cost: str):
  """(N,) bool: the control steps whose collision is paid under ``cost``.

  ``collision``: this step's contacts; ``in_contact``: whether the step
  before had one; ``touched_in_hold``: whether the held action has already
  touched during an earlier step of its hold.
  """
  if cost == COST_PER_STEP:
    return collision
  if cost == COST_PER_ONSET:
    return collision & ~in_contact
  if cost == COST_PER_HOLD:
    return collision & ~touched_in_hold
  raise ValueError(f"collision cost {cost!r} is unknown; choose one of: "
                   f"{', '.join(COLLISION_COSTS)}")
