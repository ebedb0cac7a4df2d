"""Trained Q-tables as a policy for the real robot: `Percept` in, action out.

Which tables a method needs, given as files or found in a training run's
folder (``python -m mjsoccer.train`` writes ``<run>/qtables/<name>_seed<k>.npz``):

=============  ======================  ==================  ===================
method         ``policy`` (space)      ``reflexive``       from ``run_dir``
=============  ======================  ==================  ===================
``only_qg``    Q^g (``"g"``)           none                ``qg_seed<k>``
``sum``        Q^g (``"g"``)           Q^r (``"r"``)       ``qg``, ``qr``
``switch``     Q^g (``"g"``)           Q^r (``"r"``)       ``qg``, ``qr``
``top_q``      Q^g (``"g"``)           Q^r (``"r"``)       ``qg``, ``qr``
``min_worst``  Q^g (``"g"``)           Q^r (``"r"``)       ``qg``, ``qr``
``soft_sum``   Q^g (``"g"``)           Q^r (``"r"``)       ``qg``, ``qr``
``learn``      Q^c (``"c"``)           none                ``learn_seed<k>``
``scratch``    Q^c (``"c"``)           none                ``scratch_seed<k>``
``gm_sarsa``   its Q^g (``"g"``)       its Q^r (``"r"``)   ``gm_sarsa_qg``,
                                                           ``gm_sarsa_qr``
``w_learning`` (only from a run)                           ``qg``, ``qr``,
                                                           ``w_learning_wg``,
                                                           ``w_learning_wr``
=============  ======================  ==================  ===================

(Each method's tables are `coordination.CoordinationSpec.tables`.) A memory
design's tables (``method@design`` in a run; spaces ``"g@design"``,
``"c@design"``, `mjsoccer.perception.memory`) work the same way: the design is
read from the policy table's space, and `HeldPolicy` keeps the design's memory
from the frames it sees and the actions it takes.

Without a method it is inferred from the policy table: a Q^c table is
``learn``, a Q^g table ``sum`` with a reflexive table and ``only_qg``
without. The switch rule comes from ``switch_rule``, else from the run's
``args.json``, else `coordination.DEFAULT_SWITCH_RULE`.

`HeldPolicy` acts as in simulation (`mjsoccer.rollout.episodes.run_trial`):
greedy (eq. 5, ties broken by its own generator), an action held until the
method's decision key (`decisions.DECISION_KEYS`) changes or for
``max_hold_steps`` frames, both as the tables were trained. A table is
refused (`PolicyMismatchError`) if its space does not fit the method, or if
it was trained at another image size than the perception's.
"""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
from collections.abc import Callable
from collections.abc import Mapping
from typing import Any

import numpy as np

from mjsoccer import run_folder
from mjsoccer.learners import coordination
from mjsoccer.learners import decisions
from mjsoccer.learners import holding
from mjsoccer.learners import qtable_io
from mjsoccer.perception import memory
from mjsoccer.perception.pipeline import Percept

PathLike = str | os.PathLike
RUN_ARGS_FILE = "args.json"
IMAGE_SIZE_KEY = "image_size"
MAX_HOLD_KEY = "max_hold_steps"
COMBINING_METHODS = tuple(name for name, spec in coordination.COORDINATIONS.items()
                          if spec.tables == ("qg", "qr"))
"""The methods that act on Q^g and Q^r together."""
_COMBINING = " or ".join(COMBINING_METHODS)
# What to do with a table of each space, for error messages.
SPACE_HINTS = {
    "g": "a Q^g (shooting) table: use --method only_qg, or --method "
         f"{_COMBINING} with a Q^r table as --reflexive",
    "r": "a Q^r (avoiding) table: it cannot shoot alone; give it as "
         f"--reflexive next to a Q^g --policy (--method {_COMBINING})",
    "c": "a Q^c (coordinated) table: use --method learn (or scratch)",
}


class PolicyMismatchError(ValueError):
  """The tables do not fit the method or the perception configuration."""


@dataclasses.dataclass(frozen=True)
class LoadedPolicy:
  """A coordination method with its tables, ready to act."""

  method: str
  policy: coordination.CoordinatedPolicy
  decision_key: Callable[[Mapping[str, int]], int]
  """Maps {"state_g", "state_r", "state_c"} to the state a hold lasts for."""
  record_space: str
  """State space recorded and shown: "g" or "c"."""
  max_hold_steps: int
  image_size: tuple[int, int] | None
  """(width, height) the tables were trained at; None if unrecorded."""
  tables: tuple[str, ...]
  """Paths of the tables read."""
  switch_rule: str | None = None
  design: str = memory.PAPER
  """The state design the tables learned on."""

  @property
  def record_space_name(self) -> str:
    """The recorded state's space name, with its design: "g", "c@clock", ..."""
    return memory.space_name(self.record_space, self.design)

  def describe(self) -> str:
    size = "unknown" if self.image_size is None else "x".join(
        map(str, self.image_size))
    rule = f", switch rule {self.switch_rule}" if self.switch_rule else ""
    if self.design != memory.PAPER:
      rule += f", state design {self.design}"
    return (f"method {self.method} ({', '.join(self.tables)}; trained at "
            f"{size}; actions held <= {self.max_hold_steps} frames{rule})")

  def check_image_size(self, width: int, height: int) -> None:
    """Refuses a perception size other than the one the tables learned at."""
    if self.image_size is not None and self.image_size != (width, height):
      w, h = self.image_size
      raise PolicyMismatchError(
          f"{self.tables[0]} was trained on {w}x{h} images but perception "
          f"runs at {width}x{height}: its states would mean other sizes and "
          f"distances; run perception at {w}x{h} (--width {w} --height {h}; "
          "camera frames are resized to it) or use a table trained at "
          f"{width}x{height}")


def _table_paths(method: str | None, policy: PathLike | None,
                 reflexive: PathLike | None, run_dir: PathLike | None,
                 seed: int) -> tuple[str | None, list[pathlib.Path]]:
  """(method, the paths of its tables in `CoordinationSpec.tables` order);
  the method may be inferred later from the policy table."""
  if run_dir is not None:
    if policy is not None or reflexive is not None:
      raise PolicyMismatchError(
          "give either a run folder (--run) or table files (--policy/"
          "--reflexive), not both")
    if method is None:
      raise PolicyMismatchError(
          "--run needs --method: one of " + ", ".join(coordination.COORDINATIONS))
    base, design = _split_method(method)
    paths = [run_folder.qtable_path(run_dir, decisions.with_design(name, design), seed)
             for name in coordination.get_coordination(base).tables]
    for path in paths:
      if not path.is_file():
        raise PolicyMismatchError(
            f"run folder {str(run_dir)!r} has no {path.name} (looked for "
            f"{str(path)!r}); check the folder and --seed, or train it with "
            "`python -m mjsoccer.train`")
    return method, paths
  if policy is None:
    raise PolicyMismatchError(
        "no policy given: pass --policy TABLE.npz (and --reflexive QR.npz for "
        f"{'/'.join(COMBINING_METHODS)}), or --run RUN_DIR --method NAME [--seed K]")
  names = () if method is None else coordination.get_coordination(_split_method(method)[0]).tables
  if len(names) > 2:  # More than --policy and --reflexive can give.
    raise PolicyMismatchError(
        f"--method {method} acts on {len(names)} tables ({', '.join(names)}); load it "
        f"from its training run: --run RUN_DIR --method {method}")
  paths = [pathlib.Path(policy)] + ([] if reflexive is None else [pathlib.Path(reflexive)])
  return method, paths


def _split_method(method: str) -> tuple[str, str]:
  """(registry method, state design) of ``method`` or ``method@design``."""
  try:
    return decisions.split_job(method)
  except ValueError as error:
    raise PolicyMismatchError(f"--method {method}: {error}") from None


def _load(path: pathlib.Path, role: str, expected: str, method: str | None,
          kind: str = qtable_io.KIND_Q):
  table = qtable_io.load_qtable(path, expected_kind=kind)  # Checks the layout and n_states.
  if table.space != expected:
    wanted = f"--method {method}" if method else "this policy"
    base = memory.split_space(table.space)[0]
    raise PolicyMismatchError(
        f"{wanted} needs a Q^{expected} table (state space {expected!r}) as "
        f"{role}, but {str(path)!r} holds space {table.space!r}, "
        f"{SPACE_HINTS[base]}")
  return table


def _infer_method(space: str, has_reflexive: bool, path: pathlib.Path) -> str:
  base, design = memory.split_space(space)
  if base == "c":
    return decisions.with_design("learn", design.name)
  if base == "g":
    return decisions.with_design("sum" if has_reflexive else "only_qg", design.name)
  raise PolicyMismatchError(f"{str(path)!r} is {SPACE_HINTS[base]}")


def _shared_hyperparameter(tables, key: str, paths) -> Any:
  values = {json.dumps(t.hyperparameters.get(key)) for t in tables}
  if len(values) > 1:
    found = ", ".join(f"{p}: {t.hyperparameters.get(key)}"
                      for p, t in zip(paths, tables))
    raise PolicyMismatchError(
        f"the tables disagree on {key} ({found}); they come from different "
        "training runs: use tables of one run")
  return tables[0].hyperparameters.get(key)


def _run_arg(run_dir: PathLike | None, key: str):
  """Argument ``key`` of the training run in ``run_dir`` (None if unknown)."""
  if run_dir is None:
    return None
  path = pathlib.Path(run_dir) / RUN_ARGS_FILE
  if not path.is_file():
    return None
  return json.loads(path.read_text(encoding="utf-8")).get(key)


def load_policy(*, method: str | None = None, policy: PathLike | None = None,
                reflexive: PathLike | None = None,
                run_dir: PathLike | None = None, seed: int = 0,
                switch_rule: str | None = None,
                max_hold_steps: int | None = None) -> LoadedPolicy:
  """Loads and checks the tables of a coordination method (module doc).

  ``max_hold_steps`` overrides the tables' own hold cap (default: the one
  they were trained with, else `holding.DEFAULT_MAX_HOLD_STEPS`).
  """
  method, table_paths = _table_paths(method, policy, reflexive, run_dir, seed)
  if run_dir is None:  # Table files name their design in their space.
    space = qtable_io.load_qtable(table_paths[0]).space
    if method is None:
      method = _infer_method(space, len(table_paths) > 1, table_paths[0])
    elif "@" not in method:  # --method sum works on clock_near tables too.
      method = decisions.with_design(method, memory.split_space(space)[1].name)
  base, design = _split_method(method)
  if memory.get_design(design).action_bit:
    raise PolicyMismatchError(
        f"{table_paths[0]}: design {design!r} sets a memory bit with each action (18 "
        "actions), which the robot's nine motor commands and the coordination methods do "
        "not take; it is a study (python -m mjsoccer.studies.memory_designs), not a robot "
        "policy: load a clock_near or paper table instead")
  spec = coordination.get_coordination(base)
  wants_reflexive = len(spec.tables) > 1
  if wants_reflexive and len(table_paths) == 1:
    raise PolicyMismatchError(
        f"--method {method} combines Q^g with Q^r: give the Q^r table as "
        "--reflexive QR.npz (or use --run RUN_DIR)")
  if not wants_reflexive and len(table_paths) > 1:
    raise PolicyMismatchError(
        f"--method {method} takes no --reflexive table; drop it, or use "
        f"--method {_COMBINING} to combine Q^g with Q^r")
  roles = ["--policy", "--reflexive"] if run_dir is None else ["--run"] * len(table_paths)
  tables = []
  for name, path, role in zip(spec.tables, table_paths, roles):
    table = coordination.table_spec(name)
    tables.append(_load(path, role, memory.space_name(table.space, design), method,
                        table.kind))
  paths = [str(path) for path in table_paths]
  image_size = _shared_hyperparameter(tables, IMAGE_SIZE_KEY, paths)
  trained_hold = _shared_hyperparameter(tables, MAX_HOLD_KEY, paths)
  hold = max_hold_steps if max_hold_steps is not None else (
      trained_hold or holding.DEFAULT_MAX_HOLD_STEPS)
  holding.ActionHold(hold)  # Validates it.
  rule = None
  values = {name: table.values for name, table in zip(spec.tables, tables)}
  if spec.learns:
    built = spec.policy_from_tables(values)
  else:  # Settings: given here, else the run's, else the defaults.
    rule = (switch_rule or _run_arg(run_dir, "switch_rule")
            or coordination.DEFAULT_SWITCH_RULE)
    config = coordination.fixed_method_config(
        base, switch_rule=rule, soft_sum_temperature=(
            _run_arg(run_dir, "soft_sum_temperature")
            or coordination.DEFAULT_SOFT_SUM_TEMPERATURE))
    built = spec.policy_from_tables(values, config)
    if base != "switch":
      rule = None  # Only switch has a rule to report.
  return LoadedPolicy(
      method=method, policy=built, decision_key=decisions.DECISION_KEYS[base],
      record_space=spec.record_space, max_hold_steps=int(hold),
      image_size=None if image_size is None else tuple(int(v) for v in image_size),
      tables=tuple(paths), switch_rule=rule, design=design)


@dataclasses.dataclass(frozen=True)
class Decision:
  """What the policy does at one frame."""

  action: int
  decided: bool
  """True if a new action was chosen at this frame (else it is held)."""
  record_state: int
  """The state in `LoadedPolicy.record_space` (with its design's memory), for
  status and recording."""
  q_values: np.ndarray
  """The 9 action values the policy maximises at this frame."""


def percept_states(percept: Percept) -> dict[str, int]:
  """A percept's states keyed as in the simulator's observations."""
  return {"state_g": percept.state_g, "state_r": percept.state_r,
          "state_c": percept.state_c}


class HeldPolicy:
  """Maps each frame's `Percept` to an action, holding it as in simulation.

  Call `reset` at the start of each trial (with `Perception.reset`).
  """

  def __init__(self, loaded: LoadedPolicy, rng: np.random.Generator):
    self.loaded = loaded
    self._rng = rng
    self._hold = holding.ActionHold(loaded.max_hold_steps)
    self._design = memory.get_design(loaded.design)
    self._history = memory.PerceptHistory(1)
    self._last_action: int | None = None  # None: the first frame of a trial.
    self.decisions = 0

  def reset(self) -> None:
    self._hold.reset()
    self._last_action = None

  def observed(self, percept: Percept) -> dict[str, int]:
    """The frame's states with the design's memory (the paper's: the percept's)."""
    if self._last_action is None:
      self._history.reset([0], [percept.state_g])
    else:
      self._history.record([0], [percept.state_g], [self._last_action])
    m = int(self._design.value(self._history)[0])
    observed = percept_states(percept)
    for key in ("state_g", "state_c"):
      observed[key] = int(memory.extend(observed[key], m, self._design))
    return observed

  def __call__(self, percept: Percept) -> Decision:
    observed = self.observed(percept)
    g, r, c = observed["state_g"], observed["state_r"], observed["state_c"]
    state = self.loaded.decision_key(observed)
    hold = self._hold
    decided = hold.needs_decision(state)
    if decided:
      if hold.active:
        hold.finish()
      hold.start(state, self.loaded.policy.act(g, r, c, self._rng))
      self.decisions += 1
    action = hold.action
    self._last_action = int(action)
    hold.tick(0.0)  # One frame of the held action.
    space = self.loaded.record_space
    return Decision(
        action=action, decided=decided, record_state=c if space == "c" else g,
        q_values=np.asarray(self.loaded.policy.action_values(g, r, c), np.float64))


def state_label(decision: Decision, loaded: LoadedPolicy) -> str:
  return memory.state_label(loaded.record_space_name, decision.record_state)
