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
import dataclasses
import json
import pathlib
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from mjsoccer import cli
from mjsoccer.hil import emulator as emulator_lib
from mjsoccer.hil.stop_test import measure_stop
from mjsoccer.hil.stop_test import summary_ms
from mjsoccer.hil.trials import TrialSetup
from mjsoccer.hil.trials import hil_trials
from mjsoccer.hil.trials import image_size
from mjsoccer.hil.trials import simulate_trials
from mjsoccer.learners import coordination
from mjsoccer.realrobot import policy as policy_lib
from mjsoccer.rollout import episodes
from mjsoccer.stats import mcnemar_exact_p
from mjsoccer.stats import two_proportion_p
from mjsoccer.stats import wilson_interval
from mjsoccer.tasks import soccer
from mjsoccer.training import jobs
from mjsoccer.training import tables
from mjsoccer.training.config import QUICK_OVERRIDES
from mjsoccer.training.config import TrainArgs

ALPHA = 0.05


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
  width, height = image_size(loaded)
  stops = [measure_stop(width, height) for _ in range(stop_repeats)]
  return dict(
      policy=loaded.describe(), setup=dataclasses.asdict(setup),
      mode="real time" if realtime else "lock-step",
      comparison=compare(sim, hil.reports),
      trials=[dict(trial=i, sim_success=o.success, sim_steps=o.steps,
                   hil_success=r.success, hil_steps=r.steps,
                   hil_aborted=r.aborted)
              for i, (o, r) in enumerate(zip(sim, hil.reports))],
      added_latency=summary_ms(hil.added_latency_s),
      perception=summary_ms(hil.perception_s),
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
  parser = cli.Parser(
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
  parser.add_argument("--trials", type=int, default=20,
                      help="trials, each run in the simulator and through the emulator")
  parser.add_argument("--task", default="shoot_avoid",
                      choices=("shoot", "shoot_avoid"), help="task of the trials")
  parser.add_argument("--time-limit-steps", type=int, default=1000,
                      help="control steps per trial")
  parser.add_argument("--enemy-mode", default="paper",
                      help="the enemy's behaviour (as mjsoccer.train's --enemy-mode)")
  parser.add_argument("--mission-distance", type=float, default=None,
                      help="easy missions: ball within this distance (m) of "
                           "the goal, robot behind it")
  parser.add_argument("--eval-seed", type=int, default=TrainArgs.eval_seed,
                      help="trial i is placed by [eval-seed, i], as in mjsoccer.train's tests")
  parser.add_argument("--realtime", action="store_true",
                      help="run the emulator in real time (default lock-step)")
  parser.add_argument("--stop-repeats", type=int, default=3,
                      help="pulled-port stop measurements")
  parser.add_argument("--json", help="write the figures to this file")
  args = parser.parse_args(argv)
  if args.trials < 1:
    parser.error(f"--trials {args.trials} must be a positive number of trials")
  if args.stop_repeats < 0:
    parser.error(f"--stop-repeats {args.stop_repeats} must be zero or more")
  try:  # The trials' task options, as the simulator and the emulator will check them.
    soccer.TaskOptions(time_limit_steps=args.time_limit_steps, enemy_mode=args.enemy_mode,
                       mission_distance=args.mission_distance)
  except ValueError as error:
    parser.error(emulator_lib.as_flags(str(error)))
  return args


def main(argv: Sequence[str] | None = None) -> int:
  args = parse_args(argv)
  try:
    setup = TrialSetup(task=args.task, trials=args.trials,
                       time_limit_steps=args.time_limit_steps,
                       enemy_mode=args.enemy_mode,
                       mission_distance=args.mission_distance,
                       eval_seed=args.eval_seed,
                       table_seed=args.seed)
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
  except (ValueError, OSError) as error:  # A bad table, run folder or option: one line.
    print(f"error: {error}", file=sys.stderr)
    return 2
  result = bench(loaded, setup, realtime=args.realtime,
                 stop_repeats=args.stop_repeats)
  print(text(result))
  if args.json:
    pathlib.Path(args.json).write_text(json.dumps(result, indent=2) + "\n",
                                       encoding="utf-8")
  return 0


if __name__ == "__main__":
  sys.exit(main())
