"""The training run's arguments: one typed dataclass, presets, and its CLI.

A run is a pure function of its `TrainArgs`: every random choice comes from
generators seeded from them, and everything it writes goes under `out`.
"""

from __future__ import annotations

import dataclasses
import typing

from mjsoccer import cli
from mjsoccer import files
from mjsoccer import paper
from mjsoccer.checks import check_choice
from mjsoccer.learners import coordination
from mjsoccer.learners import decisions
from mjsoccer.learners import holding
from mjsoccer.learners import modular
from mjsoccer.learners import rewards
from mjsoccer.learners import scales
from mjsoccer.learners.decisions import with_design
from mjsoccer.perception import memory
from mjsoccer.perception import pipeline
from mjsoccer.tasks import enemy as enemy_lib

TRAINABLE_DESIGNS = tuple(d for d in memory.DESIGNS if not memory.DESIGNS[d].action_bit)
"""The state designs a run can learn with: 9 actions, as every coordination
combines (a design whose action sets its memory has 18)."""
RESUMABLE_DIFFERENCES = frozenset({"out", "workers"})
"""Arguments a run may be resumed with changed: they change no result."""

ALL_METHODS = tuple(coordination.COORDINATIONS)
SIMS = ("batched", "rendered")
LEARNED_ENEMY = "learned"
ENEMY_MODES = tuple(enemy_lib.ENEMY_MODES) + (LEARNED_ENEMY,)
"""The scripted enemies, and the one learned by self-play (`mjsoccer.training.selfplay`)."""
EVAL_SOURCES = ("batched", "rendered", "projected")
GREEDY_TABLES = ("qg", "learn", "scratch")
REFERENCE_POLICIES = ("ground_truth", "state", "state_stochastic", "state_memoryless")
TEACHER_ROW = "teacher"
"""The reference row of the taught designs' teacher (it reads the true poses)."""


_arg = cli.arg


# How `parse_value` reads --seeds, for every command's help.
SEEDS_FORMAT = "a count N (seeds 0..N-1) or a comma list, e.g. 0,1,2 (2, is seed 2 alone)"


@dataclasses.dataclass(frozen=True)
class TrainArgs:
  """Everything a training run depends on."""
  preset: str = _arg("default", "starting values: 'default' (the reproduction, about 30 min on "
                                "2 cores) or 'quick' (a smoke run of 2-3 min)")
  out: str | None = _arg(None, "output folder; default runs/<name>. Rerun with the same "
                               "folder to resume an interrupted run")
  seeds: tuple[int, ...] = _arg((0, 1, 2, 3, 4), f"training seeds: {SEEDS_FORMAT}")
  methods: tuple[str, ...] = _arg(coordination.PAPER_METHODS,
                                  "coordination methods to evaluate, comma list of: "
                                  f"{', '.join(ALL_METHODS)} (default: the paper's)")
  states: tuple[str, ...] = _arg(
      ("paper", "clock_near"), "state designs, comma list of: " + ", ".join(TRAINABLE_DESIGNS)
      + " (the paper's states, and designs with a memory, mjsoccer.perception.memory); "
      "each design learns its own Q^g and coordinated tables (Q^r is shared) and "
      "its rows are named <method>@<design>; <design>+teacher takes as its Q^g a "
      "camera-only student of a teacher that reads the true poses (mjsoccer.deeprl.taught: "
      "needs the [deep] extra, about 25 min per seed on one core at the default budgets)")
  workers: int = _arg(2, "worker processes (one per CPU core)")
  sim: str = _arg("batched", "training simulator: 'batched' (N render-free simulations in one "
                             "mujoco.batch.Batch, states projected from geometry) or 'rendered' "
                             "(one dm_control env, the rendered camera)")
  num_envs: int = _arg(128, "simulations per batch with --sim batched")
  sim_threads: int = _arg(1, "physics threads per batch with --sim batched (workers x threads "
                             "should not exceed the CPU cores)")
  image_width: int = _arg(pipeline.DEFAULT_IMAGE_WIDTH, "robot camera width (px)")
  image_height: int = _arg(pipeline.DEFAULT_IMAGE_HEIGHT, "robot camera height (px)")
  camera_fov_deg: float = _arg(pipeline.DEFAULT_HORIZONTAL_FOV_DEG,
                               "robot camera's horizontal visual angle (degrees; the "
                               "paper's 30, a wide-angle webcam's 60-90)")
  time_limit_steps: int = _arg(1000, "control steps before a test trial without a goal ends")
  train_time_limit_steps: int = _arg(400, "... and a training trial: failures end sooner, so "
                                          "the budget buys more trials")
  max_hold_steps: int = _arg(holding.DEFAULT_MAX_HOLD_STEPS,
                             "cap on how long an action is held (control steps)")
  replay_updates: int = _arg(16, "replayed updates per real one (experience replay, Lin "
                                 "1992); 0 is the paper's plain online Q-learning")
  replay_capacity: int = _arg(50_000, "held-action transitions kept for replay")
  planning_sweeps: int = _arg(0, "Dyna-Q: expected backups of eq. 4/7 over the learned model "
                                 "per planning round (Sutton 1990); 0 is no planning")
  planning_interval: int = _arg(2000, "Dyna-Q: real decisions between planning rounds")
  planning_min_count: int = _arg(3, "Dyna-Q: (s, a) pairs seen fewer times are not planned")
  enemy_mode: str = _arg("paper", f"enemy: {', '.join(ENEMY_MODES)} ('learned': learned by "
                                  "self-play first, then every learning in shoot_avoid and "
                                  "every test plays it)")
  # Shooting, Q^g (eq. 4-6) with easy missions.
  qg_steps: int = _arg(300_000, "control steps to learn Q^g in the shoot task")
  qg_alpha: float = _arg(0.05, "learning rate of Q^g (0.25 before the ablation of "
                               "docs/learning.md: noisier, half the easy-mission shots)")
  qg_gamma: float = _arg(paper.GOAL_DIRECTED_GAMMA, "discount of Q^g (paper: 0.8)")
  qg_discounting: str = _arg(holding.GOAL_DIRECTED_DISCOUNTING,
                             "Q^g (and learn, scratch) discount a k-step hold by "
                             "gamma^k ('smdp') or by gamma once ('decision')")
  qg_temperature_start: float = _arg(0.1, "Boltzmann temperature of Q^g at the start")
  qg_temperature_end: float = _arg(0.02, "... and at the end of its steps")
  qg_lambda: float = _arg(0.0, "Watkins' Q(lambda) trace decay of Q^g per held action "
                              "(times the hold's discount); 0: one-step Q-learning (eq. 4)")
  trace_cut: bool = _arg(True, "Q(lambda): cut traces at exploratory actions (Watkins) or "
                               "keep them (naive Q(lambda))")
  qg_initial_value: float = _arg(0.0, "Q^g's initial values; > 0 is optimistic (the goal "
                                     "reward is 3)")
  mission_start: float | None = _arg(0.35, "easy missions: first ball-to-goal distance (m); "
                                           "None: no curriculum, random starts throughout")
  mission_step: float = _arg(0.25, "easy missions: distance added per promotion (m)")
  mission_threshold: float = _arg(0.5, "easy missions: success rate that promotes")
  mission_window: int = _arg(20, "easy missions: trials per promotion decision")
  # Avoiding, Q^r (eq. 7-9).
  qr_steps: int = _arg(100_000, "control steps to learn Q^r in the avoid task")
  qr_alpha: float = _arg(0.25, "learning rate of Q^r")
  qr_gamma: float = _arg(paper.REFLEXIVE_GAMMA, "discount of Q^r (paper: 0.1)")
  qr_discounting: str = _arg(holding.REFLEXIVE_DISCOUNTING,
                             "Q^r's discounting over a hold: 'decision' or 'smdp'")
  qr_temperature_start: float = _arg(0.5, "temperature of Q^r's collision seeking at the start")
  qr_temperature_end: float = _arg(0.05, "... and at the end")
  collision_cost: str = _arg(rewards.COST_PER_ONSET,
                             "what -1 for a collision is paid for, by every learner: each "
                             "contact's 'onset' (chosen on the coordination readings), each "
                             "contact 'step', or once per 'hold' (held action) that touched")
  # Coordination.
  coord_scale: str = _arg(scales.SCALE_NONE,
                          "Q^r brought onto Q^g's scale before the fixed methods combine them "
                          "and eq. 12 sums them: 'none' (the paper's), 'range' (each table's "
                          "value range over its visited pairs) or 'spread' (its mean max_a - "
                          "min_a over its visited states)")
  soft_sum_temperature: float = _arg(coordination.DEFAULT_SOFT_SUM_TEMPERATURE,
                                     "soft_sum's eq. 6 temperature at test (chosen on "
                                     "held-out placements)")
  switch_rule: str = _arg("only_enemy_large",
                          f"switch's rule: {', '.join(coordination.SWITCH_RULES)}")
  coord_steps: int = _arg(200_000, "control steps of learning for each learning method "
                                   "(learn, scratch, w_learning, gm_sarsa)")
  coord_alpha: float = _arg(modular.ARBITER_ALPHA, "learning rate of Q^c (as Q^g's), of w_learning's W and "
                                  "of gm_sarsa's Q^g, Q^r")
  coord_lambda: float = _arg(0.0, "Watkins' Q(lambda) trace decay of learn's and scratch's Q^c")
  coord_missions: bool = _arg(True, "learn and scratch also start from easy missions that "
                                    "move out as they succeed (as Q^g does)")
  learn_normal_temperature: tuple[float, float] = _arg(
      (coordination.NORMAL_TEMPERATURE_START, coordination.NORMAL_TEMPERATURE_END),
      "learn: temperature start,end at normal states (low)")
  learn_substate_temperature: tuple[float, float] = _arg(
      (coordination.SUBSTATE_TEMPERATURE_START, coordination.SUBSTATE_TEMPERATURE_END),
      "learn: temperature start,end at the new occluded substates (high)")
  scratch_temperature: tuple[float, float] = _arg(
      (coordination.SCRATCH_TEMPERATURE_START, coordination.SCRATCH_TEMPERATURE_END),
      "scratch: temperature start,end")
  w_temperature: tuple[float, float] = _arg(
      modular.W_TEMPERATURE, "w_learning: start,end temperature of eq. 6 over the modules' W "
                   "(which module chooses) while learning")
  gm_sarsa_temperature: tuple[float, float] = _arg(
      modular.GM_SARSA_TEMPERATURE, "gm_sarsa: start,end temperature of eq. 6 over Q^g + Q^r while learning")
  selfplay_rounds: int = _arg(3, "learned enemy: self-play rounds (the enemy learns, then "
                                 "the robot's Q^c)")
  selfplay_steps: int = _arg(100_000, "learned enemy: control steps each side learns per round")
  selfplay_eval_trials: int = _arg(50, "learned enemy: held-out trials where both greedy "
                                       "tables meet after each half-round (learning curves)")
  enemy_temperature: tuple[float, float] = _arg(
      (1.0, 0.05), "learned enemy: start,end temperature of its eq. 6 in each half-round")
  # Evaluation and outputs.
  eval_trials: int = _arg(100, "test trials per method and seed (common placements)")
  eval_sim: str = _arg("batched", "where Table 1's test trials run: 'batched' (the render-free "
                                  "simulator, states projected from the geometry), 'rendered' "
                                  "(the camera, ~10x slower) or 'projected' (one env, no render)")
  eval_seed: int = _arg(20260101, "seed of the common test placements")
  eval_mission_distance: float | None = _arg(
      None, "test from easy missions at this ball-to-goal distance (m) instead of "
            "random placements anywhere (None)")
  easy_eval_distance: float | None = _arg(
      0.4, "also test every method from easy missions at this ball-to-goal distance (m): a "
           "second Table 1 (None: only the main test)")
  gap_trials: int = _arg(40, "trials of the transfer-gap check: greedy only_qg of the first seed "
                              "with rendered and with projected states, same trials (0: off)")
  reference_policies: tuple[str, ...] = _arg(
      REFERENCE_POLICIES, "hand-written reference rows tested on the same trials: ground_truth "
                          "(true poses), state (S^g + orbit memory), state_stochastic (the "
                          "orbit's memoryless stochastic shadow), state_memoryless (S^g table)")
  reference_fit_trials: int = _arg(512, "orbit-policy trials (in shoot, placements apart from "
                                        "the tests') that fit state@<design>, the orbit read "
                                        "through each memory design's states")
  teacher_steps: int = _arg(3_000_000, "<design>+teacher: control steps of the teacher's PPO "
                                        "on the true poses, per seed")
  student_steps: int = _arg(2_000_000, "<design>+teacher: control steps of the camera-only "
                                       "recurrent student, per seed, DAgger included")
  student_dagger_steps: int = _arg(500_000, "<design>+teacher: of student_steps, those of DAgger "
                                            "from the teacher before the RL")
  student_table_trials: int = _arg(512, "<design>+teacher: training trials of each round that "
                                        "reads the student into the design's table")
  student_table_rounds: int = _arg(2, "<design>+teacher: DAgger rounds of that table, driving")
  n_bootstrap: int = _arg(2000, "bootstrap resamples for the 95% intervals")
  curve_interval: int = _arg(10_000, "training steps between behaviour-curve points (narrower "
                                     "for a budget under ten intervals); a trial counts where "
                                     "it started")
  greedy_interval: int = _arg(150_000, "training steps between greedy tests of the table being "
                                      "learned (learning curves of the greedy policy)")
  greedy_trials: int = _arg(24, "trials per greedy test, from random starts and as many from "
                                "easy missions, on held-out placements, batched simulator; 0 "
                                "turns the greedy curves off")
  greedy_tables: tuple[str, ...] = _arg(
      ("qg",), "tables whose greedy policy is tested every greedy_interval steps: any of qg, "
               "learn, scratch (each test costs 2 x greedy_trials trials, the random starts' "
               "mostly 1000 steps long)")
  checkpoint_interval: int = _arg(20_000, "training steps between checkpoints")
  sample_trials: int = _arg(1, "recorded test trials per method and outcome: its first goals "
                               "and as many failures, each a video, a .rrd and a frame strip "
                               "(0: none)")

  def __post_init__(self):
    check_choice("preset", self.preset, PRESETS)
    unknown = [m for m in self.methods if m not in ALL_METHODS]
    if unknown or not self.methods:
      raise ValueError(f"unknown method(s) {unknown}; choose from: {', '.join(ALL_METHODS)}")
    unknown = [d for d in self.states if d.partition(memory.SOURCE_MARK)[0] not in memory.DESIGNS]
    if unknown or not self.states or len(set(self.states)) != len(self.states):
      raise ValueError(f"states={','.join(self.states)}: give distinct state designs from: "
                       f"{', '.join(TRAINABLE_DESIGNS)} (or <design>+{decisions.TAUGHT}: its "
                       "Q^g taught by a privileged teacher)")
    for variant in self.states:
      try:
        decisions.check_variant(variant)
      except ValueError as error:
        raise ValueError(f"states={','.join(self.states)}: {error}") from None
    with_bits = [d for d in self.states if memory.get_design(d).action_bit]
    if with_bits:
      raise ValueError(f"states={self.states!r}: design {with_bits[0]!r} sets its memory by the "
                       "action (18 actions), and the coordination methods combine 9-action "
                       "tables; measure it with python -m mjsoccer.studies.memory_designs "
                       f"--designs {with_bits[0]}")
    if not self.seeds or len(set(self.seeds)) != len(self.seeds) or min(self.seeds) < 0:
      raise ValueError(f"seeds={self.seeds!r} must be distinct non-negative integers")
    check_choice("sim", self.sim, SIMS)
    check_choice("eval_sim", self.eval_sim, EVAL_SOURCES)
    unknown = [p for p in self.reference_policies if p not in REFERENCE_POLICIES]
    if unknown:
      raise ValueError(f"unknown reference policies {unknown}; choose from: "
                       f"{', '.join(REFERENCE_POLICIES)} (or none: --reference-policies '')")
    if not 0 < self.camera_fov_deg < 180:
      raise ValueError(f"camera_fov_deg={self.camera_fov_deg} must be in (0, 180) degrees")
    if self.reference_fit_trials < 1:
      raise ValueError(f"reference_fit_trials={self.reference_fit_trials} must be >= 1")
    if self.gap_trials < 0:
      raise ValueError(f"gap_trials={self.gap_trials} must be >= 0")
    for name in ("workers", "num_envs", "sim_threads", "image_width", "image_height",
                 "time_limit_steps", "max_hold_steps", "train_time_limit_steps",
                 "qg_steps", "qr_steps", "coord_steps", "eval_trials", "mission_window",
                 "n_bootstrap", "curve_interval", "checkpoint_interval", "teacher_steps",
                 "student_steps", "student_table_trials"):
      if getattr(self, name) < 1:
        raise ValueError(f"{name}={getattr(self, name)!r} must be a positive integer")
    if not 0 <= self.student_dagger_steps <= self.student_steps or self.student_table_rounds < 0:
      raise ValueError(f"student_dagger_steps={self.student_dagger_steps} must be in "
                       f"0..student_steps={self.student_steps}, and student_table_rounds="
                       f"{self.student_table_rounds} >= 0")
    if self.greedy_interval < 1 or self.greedy_trials < 0:
      raise ValueError(f"greedy_interval={self.greedy_interval} must be >= 1 and "
                       f"greedy_trials={self.greedy_trials} >= 0")
    unknown = [t for t in self.greedy_tables if t not in GREEDY_TABLES]
    if unknown:
      raise ValueError(f"unknown greedy tables {unknown}; choose from: {', '.join(GREEDY_TABLES)} "
                       "(or none: --greedy-tables '')")
    if self.sample_trials < 0:
      raise ValueError(f"sample_trials={self.sample_trials} must be >= 0")
    coordination.SoftSumConfig(self.soft_sum_temperature)  # Validates it.
    check_choice("switch_rule", self.switch_rule, coordination.SWITCH_RULES)
    check_choice("collision_cost", self.collision_cost, rewards.COLLISION_COSTS)
    check_choice("coord_scale", self.coord_scale, scales.SCALES)
    check_choice("enemy_mode", self.enemy_mode, ENEMY_MODES)
    if self.enemy_mode == LEARNED_ENEMY:
      self._check_learned_enemy()
    holding.check_discounting(self.qg_discounting)
    holding.check_discounting(self.qr_discounting)
    modular_methods = [m for m in self.methods if m in ("w_learning", "gm_sarsa")]
    if modular_methods and self.qr_discounting != holding.DISCOUNTING_DECISION:
      raise ValueError(f"{', '.join(modular_methods)} learn Q^r's reward per hold from its "
                       "collision count, which needs qr_discounting='decision' (got "
                       f"{self.qr_discounting!r}); drop --qr-discounting or those methods")
    if self.planning_sweeps < 0 or self.planning_interval < 1 or self.planning_min_count < 1:
      raise ValueError(f"planning_sweeps={self.planning_sweeps} must be >= 0, planning_interval="
                       f"{self.planning_interval} and planning_min_count="
                       f"{self.planning_min_count} >= 1")
    if self.replay_updates < 0 or self.replay_capacity < 1:
      raise ValueError(f"replay_updates={self.replay_updates} must be >= 0 and "
                       f"replay_capacity={self.replay_capacity} >= 1")
    for name in ("eval_mission_distance", "easy_eval_distance"):
      if getattr(self, name) is not None and not getattr(self, name) > 0:
        raise ValueError(f"{name}={getattr(self, name)} must be > 0 or None")
    for name in ("qg_lambda", "coord_lambda"):
      if not 0.0 <= getattr(self, name) <= 1.0:
        raise ValueError(f"{name}={getattr(self, name)!r} must be in [0, 1]")
    if not 0 < self.mission_threshold <= 1:
      raise ValueError(f"mission_threshold={self.mission_threshold} must be in (0, 1]")

  def _check_learned_enemy(self) -> None:
    rendered = [f"{name}={getattr(self, name)!r}" for name in ("sim", "eval_sim")
                if getattr(self, name) != "batched"]
    rendered += [f"{name}={getattr(self, name)}" for name in ("gap_trials", "sample_trials")
                 if getattr(self, name)]
    if rendered:
      raise ValueError(f"enemy_mode='learned' plays on the batched simulator only (its enemy "
                       f"sees through a projected camera); got {', '.join(rendered)}: use "
                       "--sim batched --eval-sim batched --gap-trials 0 --sample-trials 0")
    if self.easy_eval_distance is None and self.eval_mission_distance is None:
      raise ValueError("enemy_mode='learned' self-plays from easy missions at "
                       "easy_eval_distance (else eval_mission_distance); give one a "
                       "distance (default easy_eval_distance 0.4)")
    if self.selfplay_rounds < 1 or self.selfplay_steps < 1 or self.selfplay_eval_trials < 1:
      raise ValueError(f"selfplay_rounds={self.selfplay_rounds}, selfplay_steps="
                       f"{self.selfplay_steps} and selfplay_eval_trials="
                       f"{self.selfplay_eval_trials} must be positive integers")

  @property
  def learned_methods(self) -> tuple[str, ...]:
    return tuple(m for m in self.methods if coordination.get_coordination(m).learns)

  @property
  def memory_designs(self) -> tuple[str, ...]:
    """The state designs other than the paper's."""
    return tuple(d for d in self.states if d != memory.PAPER)

  def design_methods(self, design: str) -> tuple[str, ...]:
    """The methods' row names under ``design``: ``method`` for the paper's
    states, ``method@design`` otherwise."""
    return tuple(with_design(m, design) for m in self.methods)

  @property
  def reference_rows(self) -> tuple[str, ...]:
    """The reference policies tested: ``reference_policies``, and with "state"
    among them ``state@<design>`` for each memory design (the orbit policy read
    through the design's states: `mjsoccer.baselines.memory_proxy`)."""
    extra = (tuple(f"state@{d}" for d in self.memory_designs if not decisions.is_taught(d))
             if "state" in self.reference_policies else ())
    return tuple(self.reference_policies) + extra

  @property
  def taught_designs(self) -> tuple[str, ...]:
    """The ``<design>+teacher`` variants: their Q^g is a teacher's student."""
    return tuple(d for d in self.states if decisions.is_taught(d))

  @property
  def recorded_methods(self) -> tuple[str, ...]:
    """The rows whose goals and failures are recorded: the paper's states', and
    each taught design's (its student's)."""
    return tuple(m for d in self.states if d == memory.PAPER or decisions.is_taught(d)
                 for m in self.design_methods(d))

  @property
  def teacher_rows(self) -> tuple[str, ...]:
    """The teacher's reference row, tested per seed, where a design is taught."""
    return (TEACHER_ROW,) if self.taught_designs else ()

  @property
  def all_methods(self) -> tuple[str, ...]:
    """Every row of the run: each design's methods, the paper's first."""
    return tuple(m for d in self.states for m in self.design_methods(d))

  def run_name(self) -> str:
    """The default folder's name: the same arguments, the same name (so the
    same command resumes its run), with a digest of what sets the run apart."""
    digest = files.arguments_digest(self.to_json(), RESUMABLE_DIFFERENCES)
    return f"table1-{self.preset}-seeds{len(self.seeds)}-{digest}"

  def to_json(self) -> dict:
    return cli.to_json(self)

  @classmethod
  def from_json(cls, values: dict) -> "TrainArgs":
    """The inverse of `to_json`; unknown fields are refused."""
    return cli.from_json(cls, values)


QUICK_OVERRIDES = dict(
    seeds=(0,), workers=2, qg_steps=6_000, qr_steps=3_000, coord_steps=4_000,
    time_limit_steps=300, train_time_limit_steps=200, eval_trials=4, n_bootstrap=500, curve_interval=1_000,
    greedy_interval=3_000, greedy_trials=8, num_envs=16, states=("paper",),
    checkpoint_interval=2_000, mission_window=5, gap_trials=2, selfplay_rounds=2,
    selfplay_steps=2_000, selfplay_eval_trials=4)
PRESETS = {"default": {}, "quick": QUICK_OVERRIDES}


def parse_field(name: str, text: str):
  """The value of TrainArgs field ``name`` written as on the command line."""
  hints = typing.get_type_hints(TrainArgs)
  if name not in hints:
    raise ValueError(f"{name!r} is not an argument of python -m mjsoccer.train "
                     "(see its --help)")
  return parse_value(hints[name], text, name)


def parse_value(kind, text: str, name: str):
  """A field of type ``kind`` written as on the command line (``name`` for errors)."""
  origin = typing.get_origin(kind)
  if kind is bool:
    if text.lower() not in ("true", "false", "1", "0", "yes", "no"):
      raise ValueError("use true or false")
    return text.lower() in ("true", "1", "yes")
  if kind in (int, float, str):
    return kind(text)
  if kind in (float | None, int | None):
    return None if text.lower() == "none" else typing.get_args(kind)[0](text)
  if kind == str | None or kind == typing.Optional[str]:
    return text
  if origin is tuple:
    item = typing.get_args(kind)[0]
    parts = [p for p in text.split(",") if p.strip()]
    if name == "seeds" and "," not in text:
      count = int(text)
      if count < 1:
        raise ValueError("a count of seeds must be at least 1 (or give a comma list, e.g. 0,3, "
                         "or 2, for seed 2 alone)")
      return tuple(range(count))
    return tuple(item(p.strip()) for p in parts)
  raise TypeError(f"no parser for {name}: {kind}")


def parse_args(argv=None) -> TrainArgs:
  """TrainArgs from the command line: a preset, then any field overridden."""
  return cli.parse_preset_args(
      TrainArgs, PRESETS, parse_value, prog="python -m mjsoccer.train",
      description="Learn Q^g and Q^r, coordinate them every way the paper does, and "
                  "write Table 1 with learning curves, videos and Rerun replays.",
      aliases={"methods": ["--method"]}, argv=argv)
