"""The soccer tasks as dm_control environments.

>>> env = mjsoccer.tasks.load("shoot_avoid", seed=0)
"""

from mjsoccer.paper import CONTROL_TIMESTEP
from mjsoccer.paper import NUM_ACTIONS
from mjsoccer.paper import REWARD_COLLISION
from mjsoccer.paper import REWARD_GOAL
from mjsoccer.paper import action_label
from mjsoccer.tasks.soccer import TASK_KINDS
from mjsoccer.tasks.soccer import SoccerTask
from mjsoccer.tasks.soccer import TaskOptions
from mjsoccer.tasks.soccer import load

TASKS = tuple(TASK_KINDS)

__all__ = ["TASKS", "load", "TaskOptions", "SoccerTask", "NUM_ACTIONS", "action_label",
           "CONTROL_TIMESTEP", "REWARD_GOAL", "REWARD_COLLISION"]
