"""`DeepArgs`: everything one deep-RL run depends on."""

from __future__ import annotations

import dataclasses
import pathlib

from mjsoccer import cli
from mjsoccer import files
from mjsoccer.adapters.config import OBSERVATIONS
from mjsoccer.adapters.config import SHAPINGS
from mjsoccer.checks import check_choice
from mjsoccer.learners import holding
from mjsoccer.perception import memory
from mjsoccer.training.config import SEEDS_FORMAT
from mjsoccer.training.config import TrainArgs

ALGOS = ("ppo", "recurrent_ppo", "dqn")
CRITICS = ("own", "privileged")
"""``own``: the critic reads the agent's observation; ``privileged``: an
asymmetric actor-critic (`mjsoccer.deeprl.asymmetric`), the critic also reads
the true poses in training, the actor (what is tested) never."""
TRAIN_TASKS = ("shoot", "shoot_avoid")
_arg = cli.arg
_TABULAR = TrainArgs()


@dataclasses.dataclass(frozen=True)
class DeepArgs:
  """One agent, trained for ``steps`` control steps per seed and tested on
  Table 1's common trials (random starts, and easy missions)."""

  out: str = _arg("", "run folder (default: runs/deeprl-<algo>-<observation>-<task>-<steps>)")
  algo: str = _arg("ppo", "ppo, recurrent_ppo (an LSTM policy: it may learn the orbit's "
                          "memory) or dqn (the deep counterpart of eq. 4)")
  task: str = _arg("shoot", "training task: shoot (tested in shoot_avoid with shoot's view, as "
                            "only_qg is) or shoot_avoid (against the paper's enemy)")
  observation: str = _arg("features", "state (the quantised state, one-hot encoded by the "
                                      "network), onehot, features (the camera's, per colour) "
                                      "or pixels (rendered 80x60, slower)")
  design: str = _arg(memory.PAPER, "state design of state/onehot observations")
  hold: bool = _arg(False, "hold each action until the quantised state changes (or the cap), "
                           "as the tabular methods do")
  steps: int = _arg(_TABULAR.qg_steps, "control steps of experience per seed (the tabular "
                                       "Q^g's budget; the deep comparison also runs 5x it)")
  seeds: tuple[int, ...] = _arg((0, 1, 2), f"training seeds: {SEEDS_FORMAT}")
  test_trials: int = _arg(_TABULAR.eval_trials, "test trials per seed and start distribution")
  eval_seed: int = _arg(_TABULAR.eval_seed, "test trial i is placed by [eval_seed, i], as in "
                                            "mjsoccer.train")
  easy_eval_distance: float | None = _arg(_TABULAR.easy_eval_distance,
                                          "the easy-mission test's ball-to-goal distance (m); "
                                          "none: random starts only")
  time_limit_steps: int = _arg(_TABULAR.time_limit_steps, "control steps per test trial")
  test_sampling: bool = _arg(False, "test (and the greedy curve) as the policy samples its "
                                    "actions, each trial from a generator of its own; false: "
                                    "its most probable action")
  train_time_limit_steps: int = _arg(_TABULAR.train_time_limit_steps,
                                     "control steps per training episode")
  curriculum: bool = _arg(True, "learn from easy missions as Q^g does (mjsoccer.train's "
                                "curriculum: from 0.35 m, +0.25 m at 50 % success over 20 "
                                "trials, random starts past 2 m); false: "
                                "--train-mission-distance or random starts")
  train_mission_distance: float | None = _arg(None, "with --curriculum false: train from easy "
                                                    "missions at this ball-to-goal distance "
                                                    "(m); none: random starts")
  max_hold_steps: int = _arg(holding.DEFAULT_MAX_HOLD_STEPS, "the hold cap (control steps)")
  action_repeat: int = _arg(1, "without --hold: each action lasts this many control steps, in "
                               "training and in the tests")
  shaping: str = _arg("none", "the training reward's shaping on the true poses, simulation "
                              f"only (the tests count goals): {', '.join(SHAPINGS)} "
                              "(mjsoccer.tasks.privileged.SHAPINGS)")
  critic: str = _arg("own", "own (the critic reads the actor's observation) or privileged "
                            "(an asymmetric actor-critic: in training the critic also reads "
                            "the true poses; the actor, as tested, never does)")
  teacher: str = _arg("", "a teacher to imitate first (DAgger: mjsoccer.deeprl.dagger): a "
                          "deep-RL run folder of ppo on privileged, with a finished run of "
                          "each of these seeds; needs --critic privileged")
  dagger_steps: int = _arg(0, "control steps of DAgger before the RL, of the --steps budget")
  dagger_rounds: int = _arg(4, "DAgger's rounds: beta falls from 1 to 0 over them")
  hidden: tuple[int, ...] = _arg((), "hidden layers of the actor's and the critic's MLPs, "
                                    "e.g. 256,256; empty: the library's (64,64)")
  table_actor: bool = _arg(False, "the actor is a table of action preferences, one row per "
                                  "state: no hidden layer between its one-hot state and its "
                                  "logits (ppo on onehot); the critic keeps --hidden")
  table_start: str = _arg("", "with --table-actor: a Q^g file (.npz) on --design's states "
                              "whose greedy actions start the table (each row "
                              "most probable at its action; mjsoccer.studies.table_student "
                              "writes one), instead of a teacher")
  gamma: float | None = _arg(None, "the discount per decision; none: the agent's table's "
                                   "(mjsoccer.deeprl.agents.HYPERPARAMETERS: 0.99)")
  learning_rate: float | None = _arg(None, "the optimiser's step size; none: the library's "
                                           "(3e-4 for PPO, 1e-4 for DQN)")
  n_epochs: int | None = _arg(None, "PPO's epochs over each rollout; none: the agent's table's (4)")
  batch_size: int | None = _arg(None, "PPO's minibatch size; none: the agent's table's (1024)")
  num_envs: int = _arg(64, "simulations stepped together while training")
  checkpoint_steps: int = _arg(50_000, "control steps between checkpoints (a rerun resumes "
                                       "from the last)")
  greedy_trials: int = _arg(32, "trials per greedy test at each checkpoint (the learning "
                                "curve): held-out random starts and easy missions in the "
                                "training task, acting deterministically; 0: no curve")
  n_bootstrap: int = _arg(_TABULAR.n_bootstrap, "bootstrap resamples for the 95% intervals")
  torch_threads: int = _arg(1, "PyTorch threads (the simulator takes the other core)")

  def __post_init__(self):
    check_choice("algo", self.algo, ALGOS)
    check_choice("task", self.task, TRAIN_TASKS)
    check_choice("observation", self.observation, OBSERVATIONS)
    memory.get_design(self.design)
    check_choice("shaping", self.shaping, SHAPINGS)
    check_choice("critic", self.critic, CRITICS)
    if self.critic == "privileged" and (self.algo == "dqn"
                                        or self.observation not in ("onehot", "features")):
      raise ValueError(f"critic 'privileged' is an actor-critic's on a vector: it takes algo "
                       f"ppo or recurrent_ppo and observation onehot or features, not "
                       f"{self.algo} on {self.observation}")
    if self.curriculum and self.train_mission_distance is not None:
      raise ValueError(f"train_mission_distance={self.train_mission_distance} fixes the "
                       "training starts, which the curriculum moves: add --curriculum false")
    if not self.seeds or len(set(self.seeds)) != len(self.seeds) or min(self.seeds) < 0:
      raise ValueError(f"seeds={self.seeds!r} must be distinct non-negative integers")
    if bool(self.teacher) != (self.dagger_steps > 0):
      raise ValueError(f"teacher={self.teacher!r} and dagger_steps={self.dagger_steps} go "
                       "together: a teacher to imitate for that many control steps")
    if self.teacher and self.critic != "privileged":
      raise ValueError("a student imitates its teacher on the true poses appended to its "
                       "observation: add --critic privileged")
    if not 0 <= self.dagger_steps <= self.steps:
      raise ValueError(f"dagger_steps={self.dagger_steps} must be in 0..steps={self.steps}")
    if self.dagger_rounds < 1:
      raise ValueError(f"dagger_rounds={self.dagger_rounds} must be a positive integer")
    if self.table_actor and (self.algo != "ppo" or self.observation != "onehot"):
      raise ValueError(f"table_actor is a table over one-hot states: it takes algo ppo and "
                       f"observation onehot, not {self.algo} on {self.observation}")
    if self.table_start and (not self.table_actor or self.teacher):
      raise ValueError(f"table_start={self.table_start!r} starts a table actor: add "
                       "--table-actor true, and no --teacher")
    if any(size < 1 for size in self.hidden):
      raise ValueError(f"hidden={self.hidden} must be positive layer sizes")
    if self.gamma is not None and not 0.0 < self.gamma <= 1.0:
      raise ValueError(f"gamma={self.gamma} must be in (0, 1]")
    if self.learning_rate is not None and not self.learning_rate > 0:
      raise ValueError(f"learning_rate={self.learning_rate} must be > 0")
    for name in ("n_epochs", "batch_size"):
      if getattr(self, name) is not None and (self.algo == "dqn" or getattr(self, name) < 1):
        raise ValueError(f"{name}={getattr(self, name)} is PPO's: a positive integer, with "
                         "algo ppo or recurrent_ppo")
    if self.greedy_trials < 0:
      raise ValueError(f"greedy_trials={self.greedy_trials} must be >= 0 (0: no greedy curve)")
    if self.hold and self.action_repeat != 1:
      raise ValueError(f"action_repeat={self.action_repeat} with --hold: take one or the other")
    for name in ("steps", "test_trials", "time_limit_steps", "train_time_limit_steps",
                 "max_hold_steps", "action_repeat", "num_envs", "checkpoint_steps", "n_bootstrap",
                 "torch_threads"):
      if getattr(self, name) < 1:
        raise ValueError(f"{name}={getattr(self, name)} must be a positive integer")

  @property
  def row(self) -> str:
    """The agent's row in results.json: ``<algo>_<observation>[_hold][@design]``."""
    name = (f"{self.algo}_{self.observation}" + ("_hold" if self.hold else "")
            + ("" if self.action_repeat == 1 else f"_repeat{self.action_repeat}")
            + ("" if self.shaping == "none" else f"_shaped-{self.shaping}")
            + ("_privileged-critic" if self.critic == "privileged" else "")
            + ("_dagger" if self.teacher else "") + ("_table" if self.table_actor else "")
            + ("-started" if self.table_start else ""))
    return name if self.design == memory.PAPER else f"{name}@{self.design}"

  def default_out(self) -> str:
    return f"runs/deeprl-{self.row.replace('@', '-')}-{self.task}-{self.steps}"

  def to_json(self) -> dict:
    return cli.to_json(self)

  @classmethod
  def from_json(cls, values: dict) -> "DeepArgs":
    """The inverse of `to_json`; unknown fields are refused."""
    return cli.from_json(cls, values)


def check_deep_extra() -> None:
  """Refuses, with the install command, where the [deep] extra is missing."""
  try:
    import sb3_contrib  # noqa: F401
    import stable_baselines3  # noqa: F401
    import torch  # noqa: F401
  except ImportError as error:
    raise RuntimeError(f"the deep-RL agents need the [deep] extra ({error.name} is missing): "
                       "pip install -e \".[deep]\"") from None


def taught_runner(args: TrainArgs):
  """The runner of a training run's taught-design jobs (``--states
  <design>+teacher``: `mjsoccer.deeprl.taught.run_job`), for
  `mjsoccer.training.pipeline.run`; None for a run without one."""
  if not args.taught_designs:
    return None
  check_deep_extra()
  from mjsoccer.deeprl import taught
  return taught.run_job


def read_run_args(folder) -> DeepArgs:
  """The arguments deep-RL run ``folder`` was made with (its args.json)."""
  path = pathlib.Path(folder) / "args.json"
  if not path.exists():
    raise ValueError(f"{str(folder)!r} is not a deep-RL run folder (no args.json)")
  return DeepArgs.from_json(files.read_json(path))
