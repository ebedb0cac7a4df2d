"""What a vectorised soccer environment for function approximators is."""

from __future__ import annotations

import dataclasses

from mjsoccer import cli
from mjsoccer.checks import check_choice
from mjsoccer.learners import holding
from mjsoccer.perception import memory
from mjsoccer.perception import pipeline
from mjsoccer.tasks.privileged import SHAPINGS

OBSERVATIONS = ("state", "onehot", "features", "pixels", "privileged")
"""``state``: the design's quantised state as `Discrete`; ``onehot``: the same
as a one-hot vector; ``features``: the camera's features per colour, scaled
(`mjsoccer.perception.features.feature_vectors`); ``pixels``: the rendered
camera image (the rendered simulator: slower); ``privileged``: the true poses
in the robot's frame (`mjsoccer.tasks.privileged.FIELDS`), a teacher's in
simulation only: an agent on them is a teacher, never a camera-only robot."""
PRIVILEGED = "privileged"
TASKS = ("shoot", "avoid", "shoot_avoid")
DECISION_SPACE = {"shoot": "g", "avoid": "r", "shoot_avoid": "c"}
"""The state a task's agent acts on, as for the tabular learners."""
_arg = cli.arg


@dataclasses.dataclass(frozen=True)
class AdapterConfig:
  """A vectorised soccer environment for the deep-RL libraries."""

  task: str = _arg("shoot", "shoot, avoid or shoot_avoid (against the paper's enemy)")
  num_envs: int = _arg(64, "simulations stepped together")
  observation: str = _arg("state", "state (Discrete), onehot, features (the camera's, per "
                                   "colour) or pixels (rendered, slower)")
  design: str = _arg(memory.PAPER, "state design of state/onehot (mjsoccer.perception.memory)")
  hold: bool = _arg(False, "hold each action until the quantised state changes (or the cap), "
                           "as the tabular methods do; else one action per control step")
  max_hold_steps: int = _arg(holding.DEFAULT_MAX_HOLD_STEPS, "the hold cap (control steps)")
  action_repeat: int = _arg(1, "without hold: each action lasts this many control steps (or "
                               "to the trial's end)")
  time_limit_steps: int = _arg(400, "control steps per episode (the tabular training trials')")
  mission_distance: float | None = _arg(None, "easy missions: the ball within this distance "
                                              "(m) of the goal; none: random starts")
  camera_fov_deg: float = _arg(pipeline.DEFAULT_HORIZONTAL_FOV_DEG,
                               "the camera's horizontal angle (degrees)")
  image_width: int = _arg(pipeline.DEFAULT_IMAGE_WIDTH, "camera image width (pixels)")
  image_height: int = _arg(pipeline.DEFAULT_IMAGE_HEIGHT, "camera image height (pixels)")
  nthread: int = _arg(1, "physics threads")
  shaping: str = _arg("none", "a shaping reward on the true poses, simulation only: "
                              f"{', '.join(SHAPINGS)} (mjsoccer.tasks.privileged.SHAPINGS)")
  shaping_gamma: float = _arg(1.0, "the shaping's discount per decision (mjsoccer.adapters."
                                   "gym_vector.shaping_rewards)")
  rendered: bool = _arg(False, "states and features from the rendered camera (dm_control, "
                               "slower), not projected from the poses (pixels always are)")
  with_privileged: bool = _arg(False, "append the true poses (mjsoccer.tasks.privileged.FIELDS) "
                                     "to each observation, for an asymmetric critic "
                                     "(mjsoccer.deeprl.asymmetric); simulation only")
  prior_table: str = _arg("", "a Q^g file (.npz) on --design's states: each decision that takes "
                              "its greedy action in the design's state earns prior_bonus (an "
                              "imitation penalty that makes a privileged teacher imitable by "
                              "that table; mjsoccer.studies.imitable_teacher); '' for none")
  prior_bonus: float = _arg(0.0, "the reward of agreeing with prior_table, per decision")
  view: str | None = _arg(None, "the task whose view the agent gets (its state space; shoot's "
                                "features show no enemy); none: the task's own. A shoot agent "
                                "is tested in shoot_avoid with view shoot, as only_qg is")

  def __post_init__(self):
    check_choice("task", self.task, TASKS)
    check_choice("observation", self.observation, OBSERVATIONS)
    design = memory.get_design(self.design)
    if design.action_bit:
      raise ValueError(f"design {self.design!r} sets a memory bit with its 18 actions; the "
                       "adapter's actions are the nine motor pairs")
    if design.size > 1 and (self.view or self.task) == "avoid":
      raise ValueError("avoid acts on S^r, which takes no memory; use design 'paper'")
    if self.observation == PRIVILEGED and (self.hold or self.viewed_task == "avoid"):
      raise ValueError("observation 'privileged' reads the ball and acts every control step: "
                       "it takes a task with a ball and hold false")
    check_choice("shaping", self.shaping, SHAPINGS)
    if not 0.0 < self.shaping_gamma <= 1.0:
      raise ValueError(f"shaping_gamma={self.shaping_gamma} must be in (0, 1]")
    if self.rendered and (self.shaping != "none" or self.with_privileged):
      raise ValueError("rendered simulations are dm_control's, whose true poses the adapter "
                       "does not read: take shaping 'none' and with_privileged false")
    if self.with_privileged and self.observation not in ("onehot", "features"):
      raise ValueError(f"with_privileged appends the true poses to a vector; observation "
                       f"{self.observation!r} is not one: take onehot or features")
    if self.with_privileged and self.viewed_task == "avoid":
      raise ValueError("with_privileged reads the ball, which task 'avoid' has not")
    if self.shaping != "none" and self.observation == "pixels":
      raise ValueError(f"shaping {self.shaping!r} reads the batched simulator's true poses; "
                       "observation 'pixels' renders dm_control's: take shaping 'none'")
    if self.shaping != "none" and self.viewed_task == "avoid":
      raise ValueError(f"shaping {self.shaping!r} reads the ball, which task 'avoid' has not")
    if bool(self.prior_table) != (self.prior_bonus != 0.0):
      raise ValueError(f"prior_table={self.prior_table!r} and prior_bonus={self.prior_bonus} go "
                       "together: a table to agree with, and the reward of agreeing")
    if design.size > 1 and self.observation not in ("state", "onehot") and not self.prior_table:
      raise ValueError(f"design {self.design!r} shapes the quantised states only; "
                       f"observation {self.observation!r} takes design 'paper'")
    if self.hold and self.action_repeat != 1:
      raise ValueError(f"action_repeat={self.action_repeat} with hold: a held action lasts "
                       "until the state changes; take one or the other")
    for name in ("num_envs", "max_hold_steps", "action_repeat", "time_limit_steps", "image_width",
                 "image_height", "nthread"):
      if getattr(self, name) < 1:
        raise ValueError(f"{name}={getattr(self, name)} must be a positive integer")
    if self.mission_distance is not None and self.mission_distance <= 0:
      raise ValueError(f"mission_distance={self.mission_distance} must be > 0 m (or None)")
    if self.view is not None:
      check_choice("view", self.view, TASKS)
      if self.view != self.task and self.task != "shoot_avoid":
        raise ValueError(f"view={self.view!r} in task {self.task!r}: a task shows only its own "
                         "view; another view needs task shoot_avoid, which has them all")
    if not 0 < self.camera_fov_deg < 180:
      raise ValueError(f"camera_fov_deg={self.camera_fov_deg} must be in (0, 180) degrees")

  @property
  def viewed_task(self) -> str:
    return self.view or self.task

  @property
  def key(self) -> str:
    """The state key ("g", "r" or "c") the agent sees: its design's states under it."""
    return DECISION_SPACE[self.viewed_task]

  @property
  def space(self) -> str:
    """The quantised state space the agent sees (and holds by)."""
    return memory.space_name(self.key, self.design)
