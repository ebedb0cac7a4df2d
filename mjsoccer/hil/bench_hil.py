"""Hardware-in-the-loop benchmark: the real-robot loop against the simulator.

  python -m mjsoccer.hil.bench_hil --quick-train /tmp/hil --trials 20
  python -m mjsoccer.hil.bench_hil --run runs/X --method sum --trials 50

For each of N trials, from the simulator's test placements (trial i: task
seed ``[eval_seed, i]``, tie-breaking stream ``[eval_seed, i, seed, 7]``, as
`evaluation.evaluate`), the policy runs

* directly in the simulator: `episodes.run_trial`, as `evaluation.evaluate`;
* through the host loop (HIL): emulator camera -> `Camera` -> `Perception` ->
  `HeldPolicy` -> `MotorLink` over a pty -> firmware -> physics
  (`run.run_loop`, the code that drives the real robot), with the emulator
  in lock-step (default: one step per frame, simulated watchdog time) or in
  real time (``--realtime``).

It reports both success rates with Wilson 95% intervals and whether they are
statistically indistinguishable. Trials are paired (same placement), so the
test is McNemar's exact test on the discordant pairs (two-sided, alpha 0.05);
an unpaired two-proportion z-test is given too. A large p-value is a failure
to find a difference, not a proof of equality; in lock-step the trajectories
should be identical, which the count of identical trials shows directly.

It also measures the host loop's latency beyond perception per frame
(median, p95), and, over ``--stop-repeats`` runs driving forward in real time:
the time from the port vanishing (`RobotEmulator.close_port`) to the run
loop returning, and to the emulator's motors reading zero (the firmware's
watchdog: the host can no longer send STOP).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import logging
import pathlib
import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from mjsoccer import paper
from mjsoccer import tasks
from mjsoccer.hil import emulator as emulator_lib
from mjsoccer.learners import coordination
from mjsoccer.learners import decisions
from mjsoccer.perception import Perception
from mjsoccer.perception import states
from mjsoccer.realrobot import link as link_lib
from mjsoccer.realrobot import policy as policy_lib
from mjsoccer.realrobot import run as run_lib
from mjsoccer.realrobot import video
from mjsoccer.rollout import episodes
from mjsoccer.stats import mcnemar_exact_p
from mjsoccer.stats import two_proportion_p
from mjsoccer.stats import wilson_interval
from mjsoccer.training import evaluation
from mjsoccer.training import jobs
from mjsoccer.training import tables
from mjsoccer.training.config import QUICK_OVERRIDES
from mjsoccer.training.config import TrainArgs

ALPHA = 0.05
POLL_S = 0.002  # Resolution of the stop-time measurements.
RUNNING_TIMEOUT_S = 15.0  # Stop test: wait this long for the motors to run.
ZERO_TIMEOUT_S = 3.0  # Stop test: give up waiting for zero motors after this.
FRAMES_BEFORE_PULL = 10  # Stop test: frames run before the port vanishes.
# The emulated robot shares the host's CPU: on a loaded machine its ACKs come
# late, and pyserial reports a write that merely waited for the CPU as timed
# out, so the HIL links tolerate slower answers than a real robot needs. The
# stop test keeps the default 200 ms watchdog: a vanished port is seen as a
# read error, whatever these timeouts.
HIL_LINK_TOLERANCE = dict(ack_timeout_s=1.0, max_missed_acks=10,
                          write_timeout_s=5.0)
# In lock-step no wall-clock time matters, only that every frame arrives:
# the link gives up only after a minute of silence (a vanished port is still
# seen at once, as a read error).
LOCKSTEP_LINK_TOLERANCE = dict(ack_timeout_s=2.0, max_missed_acks=1000,
                               write_timeout_s=10.0)
# A real-time emulator that shares a loaded CPU can stall for a second; its
# camera is lost only after this long without a frame.
HIL_CAMERA_TIMEOUT_S = 5.0


@dataclasses.dataclass(frozen=True)
class TrialSetup:
  """The evaluation both runs share."""

  task: str = "shoot_avoid"
  trials: int = 20
  time_limit_steps: int = 1000
  enemy_mode: str = "paper"
  mission_distance: float | None = None
  """Easy missions (`TaskOptions.mission_distance`); None: anywhere."""
  eval_seed: int = TrainArgs.eval_seed
  table_seed: int = 0
  """Seed of the tables (evaluation.evaluate's tie-breaking stream uses it)."""

  def task_seed(self, trial: int):
    return evaluation.trial_seed(self.eval_seed, trial)

  def tie_rng(self, trial: int) -> np.random.Generator:
    return evaluation.tie_breaking_rng(self.eval_seed, trial, self.table_seed)


def _image_size(loaded: policy_lib.LoadedPolicy) -> tuple[int, int]:
  return loaded.image_size or run_lib.DEFAULT_IMAGE_SIZE


def simulate_trials(loaded: policy_lib.LoadedPolicy,
                    setup: TrialSetup) -> list[episodes.TrialOutcome]:
  """The trials run directly in the simulator, as `evaluation.evaluate` does."""
  width, height = _image_size(loaded)
  env = tasks.load(setup.task, seed=0, image_width=width, image_height=height,
                   time_limit_steps=setup.time_limit_steps,
                   enemy_mode=setup.enemy_mode,
                   mission_distance=setup.mission_distance)
  outcomes = []
  for trial in range(setup.trials):
    env.task.reseed(setup.task_seed(trial))
    outcomes.append(episodes.run_trial(
        env, key=decisions.decision_space(loaded.method),
        choose=evaluation.decide(loaded.policy, setup.tie_rng(trial)),
        max_hold_steps=loaded.max_hold_steps, design=loaded.design))
  env.physics.close_renderers()
  return outcomes


@dataclasses.dataclass(frozen=True)
class HilResult:
  reports: list[emulator_lib.TrialReport]
  added_latency_s: list[float]
  """Per frame: frame handed over -> command written, minus perception."""
  perception_s: list[float]
  stop_reasons: list[str]
  """Per trial: "stopped" (the trial ended), or why the host loop ended it
  early (real time only: e.g. a stalled emulator lost the camera)."""
  motors_after_run: tuple[int, int]


def hil_trials(loaded: policy_lib.LoadedPolicy, setup: TrialSetup, *,
               realtime: bool = False) -> HilResult:
  """The trials run through the host loop, the pty and the emulator."""
  width, height = _image_size(loaded)
  config = emulator_lib.EmulatorConfig(
      task=setup.task, image_width=width, image_height=height,
      time_limit_steps=setup.time_limit_steps, enemy_mode=setup.enemy_mode,
      mission_distance=setup.mission_distance, lockstep=not realtime)
  latencies: list[float] = []
  perceiving: list[float] = []
  reasons = []
  with emulator_lib.RobotEmulator(config) as emulator:
    link_config = link_lib.LinkConfig(
        port=emulator.port, action_speed=config.motor_full_scale,
        **(HIL_LINK_TOLERANCE if realtime else LOCKSTEP_LINK_TOLERANCE))
    perception = Perception()
    motors = None
    try:
      for trial in range(setup.trials):
        if motors is None or motors.error is not None:
          if motors is not None:  # Real time on a starved CPU: reconnect.
            motors.close()
          lost = threading.Event()
          motors = link_lib.MotorLink(
              link_config, on_lost=lambda error, lost=lost: lost.set()).open()
          camera = video.Camera(emulator.camera, video.CameraConfig(
              width=width, height=height, lost_timeout_s=HIL_CAMERA_TIMEOUT_S),
                                cancel=lost.is_set)
        perception.reset(emulator.reset_trial(setup.task_seed(trial), trial))
        held = policy_lib.HeldPolicy(loaded, setup.tie_rng(trial))
        report = run_lib.run_loop(
            camera, perception, held, motors, status=None,
            should_stop=lambda: emulator.trial_over, latency_log=latencies,
            perception_log=perceiving)
        reasons.append(report.stop_reason)
        if report.stop_reason != "stopped":
          if not realtime:  # Lock-step cannot lose frames: a real fault.
            raise RuntimeError(f"HIL trial {trial} ended early: {report.message}")
          emulator.end_trial()  # Counted as a failure, and reported.
    finally:
      if motors is not None:
        motors.close()
    _wait_until(lambda: emulator.motor_values == (0, 0), ZERO_TIMEOUT_S)
    motors_after = emulator.motor_values
    reports = list(emulator.reports)
  return HilResult(reports, latencies, perceiving, reasons, motors_after)


def _wait_until(condition, timeout_s: float) -> float | None:
  """Clock time at which ``condition()`` held, or None after ``timeout_s``."""
  start = time.monotonic()
  while not condition():
    if time.monotonic() - start > timeout_s:
      return None
    time.sleep(POLL_S)
  return time.monotonic()


def forward_policy(width: int, height: int) -> policy_lib.LoadedPolicy:
  """A policy that always drives forward (for the stop-time test)."""
  q_g = np.zeros((states.N_STATES_G, paper.NUM_ACTIONS))
  q_g[:, paper.FORWARD_ACTION] = 1.0
  return policy_lib.LoadedPolicy(
      method="only_qg", policy=coordination.OnlyQgPolicy(q_g),
      decision_key=decisions.DECISION_KEYS["only_qg"], record_space="g",
      max_hold_steps=1, image_size=(width, height), tables=("always-forward",))


@dataclasses.dataclass(frozen=True)
class StopTimes:
  """One pulled cable: seconds from the request to close the port to each
  event (an upper bound: the firmware thread closes it a moment later)."""

  run_stopped_s: float | None
  """The run loop returned (None: not within the timeout)."""
  motors_zero_s: float | None
  """The emulator's firmware motor values read (0, 0)."""
  stop_reason: str


@contextlib.contextmanager
def _quiet_link_errors():
  """The pulled port is expected: keep the link's error log off the output."""
  logger = logging.getLogger(link_lib.__name__)
  level = logger.level
  logger.setLevel(logging.CRITICAL)
  try:
    yield
  finally:
    logger.setLevel(level)


def measure_stop(width: int = 80, height: int = 60,
                 task: str = "shoot") -> StopTimes:
  """Drives forward in real time, pulls the port, times the stop."""
  with _quiet_link_errors():
    return _measure_stop(width, height, task)


def _measure_stop(width: int, height: int, task: str) -> StopTimes:
  config = emulator_lib.EmulatorConfig(task=task, image_width=width,
                                       image_height=height)
  loaded = forward_policy(width, height)
  with emulator_lib.RobotEmulator(config) as emulator:
    emulator.reset_trial(evaluation.trial_seed(TrainArgs.eval_seed, 0), 0)
    lost = threading.Event()
    motors = link_lib.MotorLink(
        link_lib.LinkConfig(port=emulator.port,
                            action_speed=config.motor_full_scale,
                            **HIL_LINK_TOLERANCE),
        on_lost=lambda error: lost.set()).open()
    camera = video.Camera(emulator.camera, video.CameraConfig(
        width=width, height=height, lost_timeout_s=HIL_CAMERA_TIMEOUT_S),
                          cancel=lost.is_set)
    outcome: dict[str, Any] = {}

    def drive():
      report = run_lib.run_loop(
          camera, Perception(), policy_lib.HeldPolicy(
              loaded, np.random.default_rng(0)), motors, status=None)
      outcome["ended"] = time.monotonic()
      outcome["reason"] = report.stop_reason

    thread = threading.Thread(target=drive, name="bench-hil-drive", daemon=True)
    thread.start()
    try:
      running = _wait_until(lambda: emulator.motor_values != (0, 0)
                          and camera.stats.good >= FRAMES_BEFORE_PULL,
                          RUNNING_TIMEOUT_S)
      if running is None:
        raise RuntimeError(
            f"the motors never ran within {RUNNING_TIMEOUT_S:g} s (motors "
            f"{emulator.motor_values}, {camera.stats.good} frames, run "
            f"{outcome.get('reason', 'still running')}); the HIL loop is "
            "broken or the machine starved it")
      pulled = time.monotonic()
      emulator.close_port()
      zero = _wait_until(lambda: emulator.motor_values == (0, 0),
                         ZERO_TIMEOUT_S)
      thread.join(ZERO_TIMEOUT_S)
    finally:
      motors.close()
    ended = outcome.get("ended")
    return StopTimes(
        run_stopped_s=None if ended is None else ended - pulled,
        motors_zero_s=None if zero is None else zero - pulled,
        stop_reason=outcome.get("reason", "still running"))


def _summary_ms(seconds: Sequence[float]) -> dict[str, float | None]:
  summary = run_lib.LatencySummary.of(list(seconds))
  return dict(median_ms=summary.median_ms, p95_ms=summary.p95_ms,
              max_ms=summary.max_ms, count=summary.count)


def compare(sim: Sequence[episodes.TrialOutcome],
            hil: Sequence[emulator_lib.TrialReport]) -> dict[str, Any]:
  """Success rates, intervals and the paired and unpaired tests."""
  n = len(sim)
  if n != len(hil) or n == 0:
    raise ValueError(f"need as many HIL trials as simulated ones (>= 1); "
                     f"got {len(hil)} and {n}")
  sim_ok = [o.success for o in sim]
  hil_ok = [r.success for r in hil]
  only_sim = sum(a and not b for a, b in zip(sim_ok, hil_ok))
  only_hil = sum(b and not a for a, b in zip(sim_ok, hil_ok))
  p_paired = mcnemar_exact_p(only_sim, only_hil)
  identical = sum(o.success == r.success and o.steps == r.steps
                  and o.collisions == r.collisions for o, r in zip(sim, hil))
  return dict(
      simulator=dataclasses.asdict(wilson_interval(sum(sim_ok), n)),
      hil=dataclasses.asdict(wilson_interval(sum(hil_ok), n)),
      discordant=dict(only_simulator=only_sim, only_hil=only_hil),
      mcnemar_exact_p=p_paired,
      two_proportion_p=two_proportion_p(sum(sim_ok), n, sum(hil_ok), n),
      indistinguishable=p_paired >= ALPHA,
      identical_trials=identical,
      aborted_hil_trials=sum(r.aborted for r in hil),
      test="McNemar's exact test on paired trials (two-sided, alpha 0.05)")


def bench(loaded: policy_lib.LoadedPolicy, setup: TrialSetup, *,
          realtime: bool = False, stop_repeats: int = 3) -> dict[str, Any]:
  """Runs everything the module doc lists; returns the figures."""
  start = time.monotonic()
  sim = simulate_trials(loaded, setup)
  sim_s = time.monotonic() - start
  hil = hil_trials(loaded, setup, realtime=realtime)
  hil_s = time.monotonic() - start - sim_s
  width, height = _image_size(loaded)
  stops = [measure_stop(width, height) for _ in range(stop_repeats)]
  return dict(
      policy=loaded.describe(), setup=dataclasses.asdict(setup),
      mode="real time" if realtime else "lock-step",
      comparison=compare(sim, hil.reports),
      trials=[dict(trial=i, sim_success=o.success, sim_steps=o.steps,
                   hil_success=r.success, hil_steps=r.steps,
                   hil_aborted=r.aborted)
              for i, (o, r) in enumerate(zip(sim, hil.reports))],
      added_latency=_summary_ms(hil.added_latency_s),
      perception=_summary_ms(hil.perception_s),
      motors_after_run=list(hil.motors_after_run),
      stop_times=[dataclasses.asdict(s) for s in stops],
      hil_stop_reasons=hil.stop_reasons,
      seconds=dict(simulator=sim_s, hil=hil_s))


def _stop_text(stops: list[dict]) -> str:
  def column(key):
    values = [s[key] for s in stops if s[key] is not None]
    missing = len(stops) - len(values)
    if not values:
      return "never"
    text = (f"median {1e3 * float(np.median(values)):.0f} ms, "
            f"max {1e3 * max(values):.0f} ms")
    return text + (f" ({missing} never)" if missing else "")
  return (f"port vanished -> run stopped: {column('run_stopped_s')}; "
          f"-> emulator motors zero: {column('motors_zero_s')} "
          f"over {len(stops)} pulls")


def text(result: dict[str, Any]) -> str:
  comparison = result["comparison"]
  sim = wilson_interval(comparison["simulator"]["successes"],
                        comparison["simulator"]["trials"])
  hil = wilson_interval(comparison["hil"]["successes"],
                        comparison["hil"]["trials"])
  latency, perceive = result["added_latency"], result["perception"]
  verdict = ("statistically indistinguishable" if comparison["indistinguishable"]
             else "DIFFERENT")
  return "\n".join([
      f"policy: {result['policy']}",
      f"trials: {sim.trials} on {result['setup']['task']} "
      f"({result['mode']} HIL)",
      f"  simulator success: {sim.text()}",
      f"  HIL success:       {hil.text()}",
      f"  {verdict}: McNemar exact p = {comparison['mcnemar_exact_p']:.3g} "
      f"(discordant {comparison['discordant']}), unpaired two-proportion "
      f"p = {comparison['two_proportion_p']:.3g}; identical trials "
      f"{comparison['identical_trials']}/{sim.trials}"
      + (f"; {comparison['aborted_hil_trials']} HIL trials aborted (counted "
         "as failures)" if comparison["aborted_hil_trials"] else ""),
      f"host latency beyond perception: median {latency['median_ms']:.3f} ms, "
      f"p95 {latency['p95_ms']:.3f} ms over {latency['count']} frames "
      f"(perception median {perceive['median_ms']:.3f} ms)",
      f"emulator motors after the run: {tuple(result['motors_after_run'])}",
      _stop_text(result["stop_times"]),
  ])


def quick_tables(out: str, method: str) -> None:
  """Trains the quick preset's tables that ``method`` needs, if missing."""
  args = TrainArgs(preset="quick", out=out, **QUICK_OVERRIDES)
  spec = coordination.get_coordination(method)
  names = ["qg", "qr", method] if spec.learns else list(spec.tables)
  for name in names:
    if not jobs.table_job_done(out, name, 0):
      print(f"training quick {name} table in {out} ...", flush=True)
      tables.train_table(args, name, 0)


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
  parser = argparse.ArgumentParser(
      prog="python -m mjsoccer.hil.bench_hil",
      description="Runs a policy in the simulator and through the real-robot "
                  "loop (emulator) from the same placements; compares them.")
  parser.add_argument("--policy", help="Q^g or Q^c table .npz")
  parser.add_argument("--reflexive", help="Q^r table for "
                      + "/".join(policy_lib.COMBINING_METHODS))
  parser.add_argument("--run", help="training run folder (with --method)")
  parser.add_argument("--quick-train", metavar="DIR",
                      help="train quick tables into DIR first and use them")
  parser.add_argument("--seed", type=int, default=0, help="table seed")
  parser.add_argument("--method", default=None, help="coordination method")
  parser.add_argument("--trials", type=int, default=20)
  parser.add_argument("--task", default="shoot_avoid",
                      choices=("shoot", "shoot_avoid"))
  parser.add_argument("--time-limit-steps", type=int, default=1000)
  parser.add_argument("--enemy-mode", default="paper")
  parser.add_argument("--mission-distance", type=float, default=None,
                      help="easy missions: ball within this distance (m) of "
                           "the goal, robot behind it")
  parser.add_argument("--eval-seed", type=int, default=TrainArgs.eval_seed)
  parser.add_argument("--realtime", action="store_true",
                      help="run the emulator in real time (default lock-step)")
  parser.add_argument("--stop-repeats", type=int, default=3,
                      help="pulled-port stop measurements")
  parser.add_argument("--json", help="write the figures to this file")
  return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
  args = parse_args(argv)
  run_dir = args.run
  method = args.method
  if args.quick_train:
    method = method or "only_qg"
    pathlib.Path(args.quick_train).mkdir(parents=True, exist_ok=True)
    quick_tables(args.quick_train, method)
    run_dir = args.quick_train
  loaded = policy_lib.load_policy(method=method, policy=args.policy,
                                  reflexive=args.reflexive, run_dir=run_dir,
                                  seed=args.seed)
  setup = TrialSetup(task=args.task, trials=args.trials,
                     time_limit_steps=args.time_limit_steps,
                     enemy_mode=args.enemy_mode,
                     mission_distance=args.mission_distance,
                     eval_seed=args.eval_seed,
                     table_seed=args.seed)
  result = bench(loaded, setup, realtime=args.realtime,
                 stop_repeats=args.stop_repeats)
  print(text(result))
  if args.json:
    pathlib.Path(args.json).write_text(json.dumps(result, indent=2) + "\n",
                                       encoding="utf-8")
  return 0


if __name__ == "__main__":
  sys.exit(main())
