"""The best memoryless S^g policy we can find: a direct search over tables.

A greedy Q-table on S^g is a deterministic map S^g -> action, held until the
state changes. Value iteration on the logged model (`ceiling`) finds the
best such map only if S^g were Markov; it is not, so this module searches
the maps themselves, with the batched simulator as the judge: a (1+1)
local search from a start table (the hand-written `memoryless_table`, or
value iteration's), each generation changing 1-3 entries of states the
incumbent visits (drawn in proportion to the square root of its visits) and
keeping the change when it shoots at least as many goals on the same
search placements. Selection on one fixed set of placements flatters the
winner, so the result is the best table's shoot rate on held-out
placements, batched and rendered.

  python -m mjsoccer.studies.table_search --work runs/table_search --generations 120
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import sys
import time

import numpy as np

from mjsoccer import cli
from mjsoccer import files
from mjsoccer.learners import holding
from mjsoccer.perception import states
from mjsoccer.rollout import greedy
from mjsoccer.studies import output
from mjsoccer.tasks import NUM_ACTIONS

_arg = cli.arg


@dataclasses.dataclass(frozen=True)
class SearchArgs:
  """Everything a table search depends on."""
  work: str = _arg("runs/table_search", "working folder: search.json, best_table.npz (rerun to "
                                       "resume)")
  out: str = _arg(output.report_dir("table_search"), output.REPORT_HELP)
  generations: int = _arg(120, "candidate tables tried")
  start: str = _arg("memoryless", "start table: 'memoryless' (hand-written) or a .npz with q")
  search_trials: int = _arg(192, "random-start trials every candidate is judged on (fixed)")
  test_trials: int = _arg(500, "held-out batched trials for the winner")
  rendered_test_trials: int = _arg(100, "held-out rendered trials for the winner")
  max_mutations: int = _arg(3, "entries changed per candidate, at most")
  time_limit_steps: int = _arg(1000, "control steps per trial")
  max_hold_steps: int = _arg(holding.DEFAULT_MAX_HOLD_STEPS, "cap on a hold")
  nthread: int = _arg(1, "physics threads")
  seed: int = _arg(0, "seed of the search (placements and mutations)")

  def to_json(self) -> dict:
    return dataclasses.asdict(self)


def one_hot(table: np.ndarray) -> np.ndarray:
  """The Q-table whose greedy policy is ``table``."""
  q = np.zeros((states.N_STATES_G, NUM_ACTIONS))
  q[np.arange(states.N_STATES_G), table] = 1.0
  return q


def judge(env, table: np.ndarray, *, trials: int, seed: int, args: SearchArgs):
  """Goals of ``table`` on trials seeded ``[seed, i]``, and its decision counts per state."""
  visits = np.zeros(states.N_STATES_G, np.int64)

  def decide(all_states, decision, ids):
    chosen = decision[ids]
    np.add.at(visits, chosen, 1)
    return table[chosen]

  outcomes = greedy.run_common_trials(env, key="g", decide=decide, trials=trials, seed=seed,
                                      max_hold_steps=args.max_hold_steps,
                                      time_limit_steps=args.time_limit_steps)
  return int(sum(o.success for o in outcomes)), visits


def _start_table(args: SearchArgs) -> np.ndarray:
  if args.start == "memoryless":
    from mjsoccer.baselines import state_policy
    return state_policy.memoryless_table()
  with np.load(args.start) as data:
    return np.argmax(data["q"], axis=1).astype(np.int64)


def mutate(table: np.ndarray, visits: np.ndarray, rng: np.random.Generator,
           max_mutations: int) -> tuple[np.ndarray, list[tuple[int, int]]]:
  """A copy of ``table`` with 1..max_mutations visited entries set to other actions."""
  weights = np.sqrt(visits.astype(float))
  if weights.sum() == 0:
    weights = np.ones_like(weights)
  count = min(int(rng.integers(1, max_mutations + 1)), int((weights > 0).sum()))
  picked = rng.choice(len(table), size=count, replace=False, p=weights / weights.sum())
  candidate = table.copy()
  changes = []
  for state in picked:
    action = int(rng.integers(NUM_ACTIONS - 1))
    action += int(action >= table[state])
    candidate[state] = action
    changes.append((int(state), action))
  return candidate, changes


def run(args: SearchArgs, echo=sys.stderr) -> dict:
  """Searches, writing ``search.json`` and ``best_table.npz`` after every generation."""
  from mjsoccer.tasks.batched_env import BatchedVectorEnv
  out = pathlib.Path(args.work)
  out.mkdir(parents=True, exist_ok=True)
  record_path = out / "search.json"
  rng = np.random.default_rng([args.seed, 5])
  env = BatchedVectorEnv("shoot", args.search_trials, seed=[args.seed, 1], nthread=args.nthread)
  search_seed = args.seed + 2_000_003
  if record_path.exists():
    record = files.read_json(record_path)
    ignored = ("generations", "out")
    if ({k: v for k, v in record["args"].items() if k not in ignored}
        != {k: v for k, v in args.to_json().items() if k not in ignored}):
      raise ValueError(f"{record_path} was written with other arguments; use a new --work")
    with np.load(out / "best_table.npz") as data:
      table = data["table"]
    rng.bit_generator.state = record["rng_state"]
  else:
    table = _start_table(args)
    goals, visits = judge(env, table, trials=args.search_trials, seed=search_seed, args=args)
    record = dict(args=args.to_json(), history=[dict(generation=0, goals=goals, accepted=True)],
                  best_goals=goals, visits=visits.tolist())
  visits = np.asarray(record["visits"])
  while len(record["history"]) <= args.generations:
    started = time.time()
    candidate, changes = mutate(table, visits, rng, args.max_mutations)
    goals, candidate_visits = judge(env, candidate, trials=args.search_trials, seed=search_seed,
                                    args=args)
    accepted = goals >= record["best_goals"]
    if accepted:
      table, visits = candidate, candidate_visits
      record["best_goals"], record["visits"] = goals, visits.tolist()
    entry = dict(generation=len(record["history"]), goals=goals, accepted=bool(accepted),
                 changes=changes, seconds=round(time.time() - started, 1))
    record["history"].append(entry)
    record.pop("test", None)  # The winner's test is of the final table only.
    record["rng_state"] = rng.bit_generator.state
    record["args"] = args.to_json()
    files.write_npz_atomic(out / "best_table.npz", table=table)
    files.write_json_atomic(record_path, record)
    print(json.dumps(entry | {"best": record["best_goals"]}), file=echo, flush=True)
  if "test" not in record:
    record["test"] = test_table(args, table)
    files.write_json_atomic(record_path, record)
  print(json.dumps(record["test"]), file=echo, flush=True)
  output.write(args.out, {k: v for k, v in record.items() if k != "rng_state"})
  return record


def test_table(args: SearchArgs, table: np.ndarray) -> dict:
  """Greedy shoot rate of ``table`` on held-out placements, batched and rendered."""
  return greedy.shoot_rates_from_random_starts(
      one_hot(table), seed=args.seed + 1_000_003, num_envs=128,
      batched_trials=args.test_trials, rendered_trials=args.rendered_test_trials,
      max_hold_steps=args.max_hold_steps, time_limit_steps=args.time_limit_steps,
      nthread=args.nthread)


def main(argv=None) -> int:
  run(cli.parse_scalar_args(SearchArgs, "python -m mjsoccer.studies.table_search", __doc__, argv))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
