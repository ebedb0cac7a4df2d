"""`evaluate`: tests one coordination method with one seed's tables on the
common placements (trial i always starts from the same placement and enemy
stream for every method); the reference policies' tests; the test sets."""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np

from mjsoccer import files
from mjsoccer.checks import check_choice
from mjsoccer.learners import coordination
from mjsoccer.learners import qtable_io
from mjsoccer.learners import scales
from mjsoccer.learners.decisions import decision_space
from mjsoccer.learners.decisions import split_job
from mjsoccer.learners.decisions import with_design
from mjsoccer.perception import memory
from mjsoccer.rollout import episodes
from mjsoccer.rollout import greedy
from mjsoccer.run_folder import eval_path
from mjsoccer.run_folder import reference_path
from mjsoccer.run_folder import reference_table_path
from mjsoccer.tasks import memory_env
from mjsoccer.training.config import TrainArgs
from mjsoccer.training.factories import batched_env_for
from mjsoccer.training.factories import load_pair
from mjsoccer.training.factories import load_table
from mjsoccer.training.factories import make_env
from mjsoccer.training.jobs import Progress


def build_policy(args: TrainArgs, method: str, seed: int) -> coordination.CoordinatedPolicy:
  """``method``'s policy on ``seed``'s tables (of its design, for ``method@design``)."""
  base, design = split_job(method)
  spec = coordination.get_coordination(base)
  tables = {name: load_table(args, with_design(name, design), seed) for name in spec.tables}
  if not spec.learns and {"qg", "qr"} <= set(tables):  # Combined on one scale, if asked.
    tables["qg"], tables["qr"] = load_pair(args, design, seed)
  return spec.policy_from_tables(tables, None if spec.learns else method_config(args, base))


def method_config(args: TrainArgs, method: str):
  """A fixed method's configuration from the run's arguments (None: it has none)."""
  return coordination.fixed_method_config(method, switch_rule=args.switch_rule,
                                          soft_sum_temperature=args.soft_sum_temperature)


def trial_seed(eval_seed: int, trial: int) -> list[int]:
  """The task seed of test trial `trial` of a run whose test seed is
  ``eval_seed``: the same for every method and seed (common trials)."""
  return [eval_seed, trial]


def tie_breaking_rng(eval_seed: int, trial: int, seed: int) -> np.random.Generator:
  """The generator that breaks a policy's ties in test trial `trial` of `seed`."""
  return np.random.default_rng([eval_seed, trial, seed, TIE_SALT])


TIE_SALT = 7
"""Salts the test seeds of the tie-breaking and enemy streams."""


def decide(policy, rng):
  def choose(obs, state):
    return policy.act(obs.get("state_g"), obs.get("state_r"), obs.get("state_c"), rng)
  return choose


TRANSFER_METHOD = "only_qg"
"""The method tested with rendered and with projected states: the transfer gap."""
TESTS = ("main", "easy")
"""Test sets: "main" (Table 1: random starts unless --eval-mission-distance) and
"easy" (a second Table 1 from easy missions at --easy-eval-distance)."""


def test_distance(args: TrainArgs, test: str) -> float | None:
  """The mission distance of a test set (None: random placements anywhere)."""
  check_choice("test set", test, TESTS)
  return args.eval_mission_distance if test == "main" else args.easy_eval_distance


def tests_run(args: TrainArgs) -> tuple[str, ...]:
  """The test sets of this run: the main one, and the easy one when it differs."""
  if args.easy_eval_distance is None or args.easy_eval_distance == args.eval_mission_distance:
    return ("main",)
  return TESTS


def gap_test(args: TrainArgs) -> str:
  """Where the transfer gap is measured: the easy set (shots happen there) if any."""
  return tests_run(args)[-1]


def evaluate(args: TrainArgs, method: str, seed: int, progress: Progress | None = None,
             test: str = "main", gap_source: str | None = None) -> None:
  """Tests `method` with seed `seed`'s tables on the common placements.

  Trial i starts from the placement seeded `trial_seed` for every method and
  seed. Table 1's trials run where ``args.eval_sim`` says; ``gap_source``
  ("rendered" or "projected") runs the transfer-gap copy in one dm_control
  env instead, where the two sources share placements, enemy streams and ties.
  """
  source = gap_source or args.eval_sim
  path = eval_path(args.out, method, seed, test, gap_source)
  if path.exists():
    return
  trials = args.gap_trials if gap_source else args.eval_trials
  policy = build_policy(args, method, seed)
  if source == "batched":
    counts = scales.DecisionCounts(memory.space_size(memory.space_name("g", split_job(method)[1])))
    outcomes = _evaluate_batched(args, method, seed, policy, trials, test_distance(args, test),
                                 counts)
    files.write_npz_atomic(decisions_path(path), pairs=counts.pairs)
  else:
    outcomes = _evaluate_single(args, method, seed, policy, trials, test_distance(args, test),
                                source, path.with_suffix(".partial.json"), progress)
  files.write_json_atomic(path, outcomes)
  path.with_suffix(".partial.json").unlink(missing_ok=True)
  if progress is not None:
    progress(sum(t["steps"] for t in outcomes), {"trials": len(outcomes)})


def decisions_path(trials_path: pathlib.Path) -> pathlib.Path:
  """Where a batched test's decision counts lie, beside its trials' file:
  ``seed<k>.decisions.npz``, ``pairs`` (S^g rows, 11) counts of the (s^g,
  s^r) pairs the method decided in (`scales.DecisionCounts`)."""
  return trials_path.with_suffix(".decisions.npz")


def _evaluate_batched(args: TrainArgs, method: str, seed: int, policy, trials: int,
                      distance: float | None,
                      decisions: scales.DecisionCounts | None = None) -> list[dict]:
  """The trials on the batched simulator; each trial's ties from its own generator.

  Every draw of a trial (placement, lost side, the enemy's coins and moves,
  ties) is its own, so the trials are common to every method and seed, and
  to the dm_control tests'.
  """
  return run_batched_trials(args, decision_space(method), None, trials, distance,
                            env_seed=[args.eval_seed, seed, TIE_SALT], table_seed=seed,
                            design=split_job(method)[1], policy=policy,
                            tie_rng=lambda trial: tie_breaking_rng(args.eval_seed, trial, seed),
                            decisions=decisions)


def run_batched_trials(args: TrainArgs, key: str, chooser, trials: int,
                       distance: float | None, env_seed, *,
                       max_hold_steps: int | None = None,
                       table_seed: int | None = None,
                       design: str = memory.PAPER,
                       policy: coordination.CoordinatedPolicy | None = None,
                       tie_rng=None,
                       decisions: scales.DecisionCounts | None = None) -> list[dict]:
  """Common test trials 0..trials-1 of shoot_avoid on the batched simulator.

  ``chooser(trial)`` gives, at the start of each trial, the function
  ``(state_g, state_r, state_c, poses) -> action`` that decides for it (a
  fresh one per trial, so a policy's memory or tie-breaking stream is its
  own); ``poses()`` gives that simulation's true ``{object: (x, y, yaw)}``,
  for the ground-truth controller. ``max_hold_steps`` defaults to the args'.
  The learned enemy is ``table_seed``'s (default: the first seed's). The
  states are ``design``'s. Or, with ``chooser`` None, ``policy`` decides for
  every trial, its ties in trial i broken through ``tie_rng(i)``: its
  `act_many` for all deciding trials at once, the same actions and draws.
  ``decisions``, where given, counts the (s^g, s^r) pairs decided in.
  """
  env = memory_env.with_memory(
      batched_env_for(args, "shoot_avoid", min(args.num_envs, trials), env_seed,
                      args.seeds[0] if table_seed is None else table_seed), design)
  deciders: list = [None] * env.num_envs

  tie_rngs: list = [None] * env.num_envs

  def on_start(index, trial):
    if chooser is None:
      tie_rngs[index] = tie_rng(trial)
    else:
      deciders[index] = chooser(trial)

  def choose(all_states, decision, ids):
    g, r, c = (all_states[s] for s in ("g", "r", "c"))
    if decisions is not None:
      decisions.add(g[ids], r[ids])
    if chooser is None:
      return policy.act_many(g[ids], r[ids], c[ids], [tie_rngs[i] for i in ids.tolist()])
    current: dict = {}

    def poses_of(index):
      def poses():
        if not current:
          current.update(env.physics.poses())
        return {name: tuple(values[index]) for name, values in current.items()}
      return poses
    return np.array([deciders[i](int(g[i]), int(r[i]), int(c[i]), poses_of(i))
                     for i in ids.tolist()], np.int64)

  outcomes = greedy.run_common_trials(
      env, key=key, decide=choose, trials=trials, seed=args.eval_seed,
      max_hold_steps=args.max_hold_steps if max_hold_steps is None else max_hold_steps,
      time_limit_steps=args.time_limit_steps, mission_distance=distance, on_start=on_start)
  env.close()
  return [dataclasses.asdict(o) for o in outcomes]


def _evaluate_single(args: TrainArgs, method: str, seed: int, policy, trials: int,
                     distance: float | None, source: str, partial: pathlib.Path,
                     progress: Progress | None) -> list[dict]:
  """The trials in one dm_control env (rendered or projected), resumable per trial."""
  done = files.read_json(partial) if partial.exists() else []
  env = make_env(args, "shoot_avoid", seed=0, training=False,
                 state_source="rendered" if source == "rendered" else "projected")
  steps = sum(t["steps"] for t in done)
  env.task.mission_distance = distance
  for index in range(len(done), trials):
    env.task.reseed(trial_seed(args.eval_seed, index))
    rng = tie_breaking_rng(args.eval_seed, index, seed)
    outcome = episodes.run_trial(env, key=decision_space(method), choose=decide(policy, rng),
                                 max_hold_steps=args.max_hold_steps,
                                 design=split_job(method)[1])
    done.append(dataclasses.asdict(outcome))
    steps += outcome.steps
    files.write_json_atomic(partial, done)
    if progress is not None:
      rate = 100.0 * float(np.mean([t["success"] for t in done]))
      progress(steps, {"shoot%": round(rate, 1), "trials": len(done)})
  env.physics.close_renderers()
  return done


def evaluate_reference(args: TrainArgs, policy_name: str, test: str,
                       progress: Progress | None = None) -> None:
  """Tests a hand-written reference policy (`mjsoccer.baselines`) on the
  common trials of ``test``, in shoot_avoid (it ignores the enemy), on the
  batched simulator: the state policies read the projected S^g, the states
  Table 1's batched tests see; the ground-truth controller reads the true
  poses and decides every step; ``state@<design>`` is the orbit policy read
  through a memory design's S^g (`orbit_proxy_table`), on that design's states."""
  from mjsoccer.baselines import evaluate as baselines
  from mjsoccer.baselines import ground_truth
  path = reference_path(args.out, policy_name, test)
  if path.exists():
    return
  distance = test_distance(args, test)
  hold = None
  design = split_job(policy_name)[1]
  if design != memory.PAPER:
    table = orbit_proxy_table(args, design)

    def chooser(trial):
      return lambda g, r, c, poses: int(table[g])
  elif policy_name == "ground_truth":
    hold = 1

    def chooser(trial):
      return lambda g, r, c, poses: ground_truth.ground_truth_action(
          poses()["robot"], poses()["ball"])
  else:
    make = baselines.state_policy_maker(policy_name)

    def chooser(trial):
      policy = make(tie_breaking_rng(args.eval_seed, trial, 0))
      return lambda g, r, c, poses: policy(g)
  outcomes = run_batched_trials(args, "g", chooser, args.eval_trials, distance,
                                env_seed=[args.eval_seed, TIE_SALT], max_hold_steps=hold,
                                design=design)
  files.write_json_atomic(path, outcomes)
  if progress is not None:
    progress(sum(t["steps"] for t in outcomes), {"trials": len(outcomes)})


def orbit_proxy_table(args: TrainArgs, design: str) -> np.ndarray:
  """The orbit policy as a deterministic table over ``design``'s S^g
  (`mjsoccer.baselines.memory_proxy`), fitted once per run on the orbit's own
  trials in shoot (placements apart from every test's) and kept as a Q-table
  file: ``state@<design>``'s reference row, which the real robot loads too."""
  from mjsoccer.baselines import memory_proxy
  name = f"state@{design}"
  path = reference_table_path(args.out, name)
  space = memory.space_name("g", design)
  if path.exists():
    return qtable_io.load_qtable(path, expected_space=space).values.argmax(axis=1)
  counts, fit = memory_proxy.orbit_counts(memory.get_design(design), args.reference_fit_trials,
                                          nthread=args.sim_threads,
                                          camera_fov_deg=args.camera_fov_deg)
  table = memory_proxy.proxy_table(memory.get_design(design), counts)
  path.parent.mkdir(parents=True, exist_ok=True)
  qtable_io.save_qtable(path, memory_proxy.proxy_q(table), space=space,
                        hyperparameters=dict(fit_seed=memory_proxy.FIT_SEED), seed=None,
                        extra=dict(fit, policy=name, task="shoot"))
  return table
