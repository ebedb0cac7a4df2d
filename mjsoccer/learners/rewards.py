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
