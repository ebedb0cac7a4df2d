"""Which memory design lets the robot shoot from anywhere? Measured per design.

For each state design (`mjsoccer.perception.memory`) this study reports:

* ``n_states``: the size of its S^g (and S^c);
* ``orbit_proxy``: a ceiling proxy, what the hand-written orbit policy
  (`mjsoccer.baselines.state_policy.OrbitPolicy`) scores when it can read only
  that state: the orbit policy plays ``fit_trials`` trials, every control step
  of its won trials counts its action in the design's state it was taken in,
  and the proxy is the deterministic table of each state's most counted action
  (states never met take the hand-written memoryless table's action), tested
  greedily with the design's hold rule;
* ``learned_qg``: what a greedy Q^g learned on it (eqs. 4-6, the run's
  devices and easy missions, `mjsoccer.training.tables.train_table`) scores.

Both tests are random starts in ``--task`` on common placements (trial i
placed by ``[seed, i]``, the same for every design), on the batched simulator.

  python -m mjsoccer.studies.memory_designs --designs paper,clock,turn

writes its tables to ``--work`` (runs/memory_designs) and its figures to
``--out`` (docs/results/memory_designs/results.json).
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import time

import numpy as np

from mjsoccer import cli
from mjsoccer import run_folder
from mjsoccer.baselines.memory_proxy import FIT_SEED
from mjsoccer.baselines.memory_proxy import orbit_counts
from mjsoccer.baselines.memory_proxy import proxy_q
from mjsoccer.baselines.memory_proxy import proxy_table
from mjsoccer.learners import holding
from mjsoccer.learners import qtable_io
from mjsoccer.perception import memory
from mjsoccer.perception.pipeline import DEFAULT_HORIZONTAL_FOV_DEG
from mjsoccer.rollout import greedy
from mjsoccer.stats import wilson_interval
from mjsoccer.studies import output
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.tasks.memory_env import with_memory
from mjsoccer.training import config
from mjsoccer.training import tables

TEST_SEED = 20261220
TIME_LIMIT_STEPS = 1000

PROG = "python -m mjsoccer.studies.memory_designs"


def _env(task: str, n: int, seed, design, nthread: int,
         camera_fov_deg: float = DEFAULT_HORIZONTAL_FOV_DEG):
  return with_memory(BatchedVectorEnv(task, n, seed=seed, nthread=nthread,
                                      camera_fov_deg=camera_fov_deg), design)


def test_table(design: memory.MemoryDesign, table: np.ndarray, trials: int,
               **options) -> dict:
  """Greedy test of a deterministic table (one action a state) from random starts."""
  return test_q(design, proxy_q(table, design.n_actions), trials, **options)


def test_q(design: memory.MemoryDesign, q: np.ndarray, trials: int, *, seed: int = TEST_SEED,
           task: str = "shoot", nthread: int = 1,
           camera_fov_deg: float = DEFAULT_HORIZONTAL_FOV_DEG) -> dict:
  """Greedy (eq. 5) test of ``q`` from random starts: rate, interval, steps."""
  env = _env(task, min(128, trials), [seed, 3], design, nthread, camera_fov_deg)
  result = greedy.run_greedy(env, q, key="g", trials=trials, seed=seed,
                             max_hold_steps=holding.DEFAULT_MAX_HOLD_STEPS,
                             time_limit_steps=TIME_LIMIT_STEPS)
  env.close()
  interval = wilson_interval(result.goals, trials)
  return dict(trials=trials, goals=result.goals, shoot_rate=round(result.shoot_rate, 1),
              interval=[round(100 * interval.low, 1), round(100 * interval.high, 1)],
              steps_to_shoot=result.steps_to_shoot)


def learn_qg(design: memory.MemoryDesign, args: config.TrainArgs, seed: int) -> np.ndarray:
  """Q^g of ``seed`` learned on ``design`` by the run's `train_table`."""
  name = "qg" if design.name == memory.PAPER else f"qg@{design.name}"
  tables.train_table(args, name, seed)
  return qtable_io.load_qtable(run_folder.qtable_path(args.out, name, seed)).values


def main(argv=None) -> int:
  parser = cli.Parser(prog=PROG, description=__doc__.split("\n\n")[0])
  parser.add_argument("--designs", default=tuple(memory.DESIGNS),
                      type=cli.choice_list("state design", memory.DESIGNS),
                      help=f"comma list of: {', '.join(memory.DESIGNS)}")
  parser.add_argument("--fit-trials", type=int, default=512, help="orbit-policy trials counted")
  parser.add_argument("--test-trials", type=int, default=300, help="test trials per table")
  parser.add_argument("--qg-steps", type=int, default=300_000,
                      help="control steps to learn each Q^g (0: no learning)")
  parser.add_argument("--seeds", type=cli.int_list, default=(0,),
                      help="comma list of training seeds")
  parser.add_argument("--task", default="shoot", choices=("shoot", "shoot_avoid"),
                      help="task the designs are learned and tested in")
  parser.add_argument("--camera-fov", type=float, default=DEFAULT_HORIZONTAL_FOV_DEG,
                      help="the camera's horizontal angle (degrees)")
  parser.add_argument("--work", default="runs/memory_designs",
                      help="working folder for the learned tables (default: %(default)s)")
  parser.add_argument("--out", default=output.report_dir("memory_designs"),
                      help=output.REPORT_HELP + " (default: %(default)s)")
  options = parser.parse_args(argv)
  designs = [memory.get_design(name) for name in options.designs]
  seeds = list(options.seeds)
  out = pathlib.Path(options.work)
  out.mkdir(parents=True, exist_ok=True)
  args = config.TrainArgs(out=str(out / "training"), qg_steps=max(options.qg_steps, 1),
                          greedy_trials=0, camera_fov_deg=options.camera_fov)
  common = dict(task=options.task, camera_fov_deg=options.camera_fov)
  rows = {}
  for design in designs:
    started = time.monotonic()
    counts, fit = orbit_counts(design, options.fit_trials, **common)
    row = dict(n_states_g=memory.space_size(memory.space_name("g", design)),
               n_states_c=memory.space_size(memory.space_name("c", design)), **fit)
    row["orbit_proxy"] = test_table(design, proxy_table(design, counts), options.test_trials,
                                    **common)
    if options.qg_steps > 0:
      row["learned_qg"] = {str(seed): test_q(design, learn_qg(design, args, seed),
                                             options.test_trials, **common)
                           for seed in seeds}
    row["wall_s"] = round(time.monotonic() - started, 1)
    rows[design.name] = row
    print(json.dumps({design.name: row}), flush=True)
  output.write(options.out, dict(
      task=options.task, camera_fov_deg=options.camera_fov, test_seed=TEST_SEED, fit_seed=FIT_SEED,
      qg_steps=options.qg_steps,
      args=dataclasses.asdict(args), designs=rows))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
