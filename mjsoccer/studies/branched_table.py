"""A Q^g table improved by branches from saved simulator states.

  python -m mjsoccer.studies.branched_table --start RUN/qtables/qg@clock_near+teacher_seed0.npz \
      --seed 0 --iterations 12 --work runs/branched_table

Policy iteration for a table over aliased states, with the simulator's
state as its privileged critic. Each iteration the table plays
``--search-trials`` trials from random starts in `shoot` and is saved at its
decisions (`mjsoccer.rollout.branches`). Screening: up to ``--per-state``
saves of each state, from the state most trials enter down, ``--saves`` in
all, are played on with each of the other eight actions for ``--horizon``
control steps; the table's own continuation is the saved trial's. A branch
changes the save's decision alone, held until the state changes
(``--change first``), or the state's action at every later visit too
(``--change whole``: the table changed in that state). A goal ``n`` steps
after the save is worth ``gamma**n``, no goal 0; an action's advantage in a
state is its mean over the state's saves, paired save by save, so the
placement, the memory and the moment are the same for both actions.
Confirmation: the ``--candidates`` best actions of the screening (by gain,
the advantage times the share of trials that enter the state; paired t at
least ``--screen-t``) are branched again at ``--confirm-saves`` fresh saves
of their state, so that the best of nine is not judged by the samples that
chose it. The ``--changes`` confirmed ones with the largest gain and a fresh
paired t of at least ``--min-t`` are made together; the changed table is
kept if it scores at least as many goals on the same search trials, else
the change is halved until it does or nothing is left.

Each iteration's table is a Q^g file of a run folder ``<work>/iter<k>`` and is
tested as `mjsoccer.train` tests ``only_qg@<design>`` (Table 1's common
trials in shoot_avoid against the paper's enemy, from random starts,
`mjsoccer.studies.table_student.test_table`), so the real robot and the
coordination methods load it as any Q^g. Only the learning reads the
simulator's state; the table reads the camera's states, as ever.
"""

from __future__ import annotations

import pathlib
import time

import numpy as np

from mjsoccer import cli
from mjsoccer import files
from mjsoccer.baselines.memory_proxy import proxy_q
from mjsoccer.learners import holding
from mjsoccer.learners import qtable_io
from mjsoccer.paper import NUM_ACTIONS
from mjsoccer.perception import memory
from mjsoccer.rollout import branches
from mjsoccer.studies import output
from mjsoccer.studies.table_student import test_table
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.tasks.memory_env import with_memory

PROG = "python -m mjsoccer.studies.branched_table"
SEARCH_SEED = 4242
"""Search trial i of seed s is placed by ``[SEARCH_SEED, s, i]``: apart from every test."""
TIME_LIMIT_STEPS = 1000


def start_table(path) -> tuple[np.ndarray, str]:
  """The deterministic table of a Q^g file (its greedy action per state) and
  its state design."""
  loaded = qtable_io.load_qtable(path)
  base, design = memory.split_space(loaded.space)
  if base != "g":
    raise ValueError(f"{path} is a table over S^{base}; start from a Q^g file "
                     "(qtables/qg*_seed<k>.npz)")
  return loaded.values.argmax(axis=1), design.name


def trials_visiting(play: branches.TablePlay, n_states: int) -> np.ndarray:
  """Per state: how many of the play's trials entered it."""
  pairs = np.unique(np.stack([play.saves.state, play.saves.trial]), axis=1)
  return np.bincount(pairs[0], minlength=n_states)


def choose_saves(play: branches.TablePlay, visiting: np.ndarray, *, per_state: int, budget: int,
                 rng: np.random.Generator, states=None, exclude=None) -> np.ndarray:
  """Up to ``per_state`` saves of each state (of ``states``, else all), drawn
  at random, from the state most trials entered down, ``budget`` in all;
  never a save of ``exclude``."""
  saves = play.saves
  allowed = np.ones(len(saves), bool)
  if exclude is not None:
    allowed[exclude] = False
  order = np.argsort(-visiting, kind="stable") if states is None else np.asarray(states)
  chosen: list[np.ndarray] = []
  left = budget
  for state in order:
    if left <= 0 or visiting[state] == 0:
      break
    of_state = np.flatnonzero((saves.state == state) & allowed)
    take = rng.choice(of_state, min(per_state, of_state.size, left), replace=False)
    chosen.append(take)
    left -= take.size
  return np.concatenate(chosen) if chosen else np.zeros(0, np.int64)


def _values(steps: np.ndarray, gamma: float) -> np.ndarray:
  return np.where(steps >= 0, gamma ** np.maximum(steps, 0), 0.0)


def base_steps(play: branches.TablePlay, saves: branches.Saves, horizon: int) -> np.ndarray:
  """The table's own continuation of each save: its saved trial's steps to
  the goal, -1 without one within the horizon."""
  goal = play.goal_step[saves.trial]
  return np.where((goal >= 0) & (goal - saves.step <= horizon), goal - saves.step, -1)


def advantages(saves: branches.Saves, base: np.ndarray, branch_steps: np.ndarray,
               gamma: float) -> dict[int, tuple[np.ndarray, np.ndarray, int]]:
  """Per state: the mean and standard error of each action's paired
  advantage over the table's action (0 at the table's action), and the
  state's number of saves. ``branch_steps`` is (saves, actions), the table's
  column the base trial's."""
  diff = _values(branch_steps, gamma) - _values(base, gamma)[:, None]
  out = {}
  for state in np.unique(saves.state).tolist():
    rows = diff[saves.state == state]
    n = rows.shape[0]
    se = rows.std(axis=0, ddof=1) / np.sqrt(n) if n > 1 else np.full(rows.shape[1], np.inf)
    out[state] = (rows.mean(axis=0), se, n)
  return out


def propose(table: np.ndarray, found: dict, visiting: np.ndarray, trials: int, *,
            changes: int, min_t: float) -> list[dict]:
  """The ``changes`` states whose best action gains most per trial (its
  advantage times the share of trials that enter the state), among those
  whose advantage has a paired t of at least ``min_t``."""
  candidates = []
  for state, (mean, se, n) in found.items():
    best = int(np.argmax(mean))
    if best == table[state] or mean[best] <= 0:
      continue
    t = mean[best] / se[best] if se[best] > 0 else np.inf
    if t < min_t:
      continue
    candidates.append(dict(state=state, action=best, was=int(table[state]),
                           advantage=float(mean[best]), t=float(min(t, 99.0)), saves=n,
                           gain=float(mean[best] * visiting[state] / trials)))
  candidates.sort(key=lambda c: -c["gain"])
  return candidates[:changes]


class _Brancher:
  """Branches of one iteration's table, and the control steps they cost: to
  the goal, else to the horizon or the time limit (a rare physics fault ends
  a branch sooner, and is counted to its limit)."""

  def __init__(self, env, horizon: int, whole: bool):
    self.env, self.horizon, self.whole, self.steps = env, horizon, whole, 0

  def __call__(self, table, saves: branches.Saves, actions) -> np.ndarray:
    found = branches.branch_goal_steps(self.env, table, saves, actions, horizon=self.horizon,
                                       time_limit_steps=TIME_LIMIT_STEPS, whole=self.whole)
    limit = np.minimum(self.horizon, TIME_LIMIT_STEPS - saves.step)
    self.steps += int(np.where(found >= 0, found, limit).sum())
    return found


def screen(brancher, table, play, chosen_index, gamma) -> dict:
  """Every other action branched at each chosen save: per state, the paired
  advantages of all nine (`advantages`)."""
  chosen = play.saves.take(chosen_index)
  others = np.array([[a for a in range(NUM_ACTIONS) if a != b] for b in range(NUM_ACTIONS)])
  alternatives = others[table[chosen.state]]  # (saves, 8)
  flat = brancher(table, chosen.take(np.repeat(np.arange(len(chosen)), NUM_ACTIONS - 1)),
                  alternatives.reshape(-1))
  steps = np.full((len(chosen), NUM_ACTIONS), -1, np.int64)
  np.put_along_axis(steps, alternatives, flat.reshape(len(chosen), -1), axis=1)
  base = base_steps(play, chosen, brancher.horizon)
  np.put_along_axis(steps, table[chosen.state][:, None], base[:, None], axis=1)
  return advantages(chosen, base, steps, gamma)


def confirm(brancher, table, play, candidates, visiting, rng, *, saves_each: int, exclude,
            gamma: float, trials: int, min_t: float) -> list[dict]:
  """Each candidate's action branched again at fresh saves of its state, so
  that the winner of the screening's nine is not judged by the samples that
  chose it; those whose fresh paired t is at least ``min_t``, with their
  fresh figures, by gain."""
  if not candidates:
    return []
  states = [c["state"] for c in candidates]
  index = choose_saves(play, visiting, per_state=saves_each, budget=saves_each * len(states),
                       rng=rng, states=states, exclude=exclude)
  chosen = play.saves.take(index)
  action_of = {c["state"]: c["action"] for c in candidates}
  found = brancher(table, chosen, np.array([action_of[s] for s in chosen.state.tolist()]))
  diff = _values(found, gamma) - _values(base_steps(play, chosen, brancher.horizon), gamma)
  kept = []
  for candidate in candidates:
    rows = diff[chosen.state == candidate["state"]]
    if rows.size < 2:
      continue
    mean, se = rows.mean(), rows.std(ddof=1) / np.sqrt(rows.size)
    t = mean / se if se > 0 else (np.inf if mean > 0 else 0.0)
    if mean > 0 and t >= min_t:
      kept.append(candidate | dict(screened_advantage=candidate["advantage"],
                                   advantage=float(mean), t=float(min(t, 99.0)),
                                   saves=int(rows.size),
                                   gain=float(mean * visiting[candidate["state"]] / trials)))
  kept.sort(key=lambda c: -c["gain"])
  return kept


def run(options) -> dict:
  table, design = start_table(options.start)
  work = pathlib.Path(options.work)
  rng = np.random.default_rng([options.seed, 7])
  env = with_memory(BatchedVectorEnv("shoot", options.envs, seed=[options.seed, 5],
                                     nthread=options.threads), design)
  seeds = [[SEARCH_SEED, options.seed, i] for i in range(options.search_trials)]
  brancher = _Brancher(env, options.horizon, options.change == "whole")
  iterations = []
  changes = options.changes
  started = time.monotonic()
  play = branches.play_table(env, table, seeds, save=True, time_limit_steps=TIME_LIMIT_STEPS,
                             mission_distance=options.search_distance)
  played = 0
  for index in range(options.iterations + 1):
    began = time.monotonic()
    tested = test_table(work / f"iter{index}", proxy_q(table), design, options.seed,
                        options.trials, extra=dict(branched_from=str(options.start),
                                                   iteration=index),
                        max_hold_steps=options.max_hold_steps)
    record = dict(iteration=index, search_goals=play.goals, only_qg=tested, changes=changes)
    print(f"iteration {index}: search {play.goals}/{len(seeds)}, "
          f"only_qg@{design} {tested['rate']} %", flush=True)
    if index == options.iterations:
      iterations.append(record | dict(wall_s=round(time.monotonic() - began, 1)))
      break
    visiting = trials_visiting(play, table.size)
    screened = choose_saves(play, visiting, per_state=options.per_state, budget=options.saves,
                            rng=rng)
    found = screen(brancher, table, play, screened, options.gamma)
    candidates = propose(table, found, visiting, len(seeds), changes=options.candidates,
                         min_t=options.screen_t)
    proposed = confirm(brancher, table, play, candidates, visiting, rng,
                       saves_each=options.confirm_saves, exclude=screened,
                       gamma=options.gamma, trials=len(seeds), min_t=options.min_t)[:changes]
    record |= dict(saves=int(screened.size), states_branched=len(found),
                   candidates=len(candidates), proposed=len(proposed))
    accepted = False
    while proposed:
      candidate = table.copy()
      for change in proposed:
        candidate[change["state"]] = change["action"]
      trial_play = branches.play_table(env, candidate, seeds, save=True,
                                       time_limit_steps=TIME_LIMIT_STEPS,
                                       mission_distance=options.search_distance)
      played += int(np.where(trial_play.goal_step >= 0, trial_play.goal_step,
                             TIME_LIMIT_STEPS).sum())
      if trial_play.goals >= play.goals:
        table, play, accepted = candidate, trial_play, True
        record |= dict(accepted=[dict(c) for c in proposed], accepted_goals=trial_play.goals)
        break
      record.setdefault("rejected", []).append(dict(changes=len(proposed),
                                                    goals=trial_play.goals))
      proposed = proposed[:len(proposed) // 2]
    changes = options.changes if accepted else max(1, changes // 2)
    iterations.append(record | dict(wall_s=round(time.monotonic() - began, 1)))
    files.write_json_atomic(work / "iterations.json", iterations)
  env.close()
  return dict(start=str(options.start), seed=options.seed, design=design,
              search_trials=options.search_trials, search_distance=options.search_distance,
              saves=options.saves,
              per_state=options.per_state, horizon=options.horizon, gamma=options.gamma,
              change=options.change, screen_t=options.screen_t, candidates=options.candidates,
              confirm_saves=options.confirm_saves, min_t=options.min_t,
              branch_steps=brancher.steps, search_steps=played, iterations=iterations,
              wall_s=round(time.monotonic() - started, 1))


_OPTIONS = (  # flag, type, default, help: the study's counts and thresholds.
    ("--iterations", int, 10, "iterations of screening, confirmation and change"),
    ("--search-trials", int, 512, "trials each table plays, and is judged on"),
    ("--search-distance", float, None,
     "the search trials' easy-mission distance in metres ([8]); unset: random starts"),
    ("--saves", int, 2048, "saves screened per iteration"),
    ("--per-state", int, 8, "saves per state screened at most"),
    ("--horizon", int, 300, "control steps a branch plays after its save"),
    ("--gamma", float, 0.998, "a goal n control steps after the save is worth gamma**n"),
    ("--screen-t", float, 1.0, "the screening's paired t that makes an action a candidate"),
    ("--candidates", int, 64, "candidates confirmed per iteration at most"),
    ("--confirm-saves", int, 24, "fresh saves each candidate is branched at"),
    ("--min-t", float, 2.0, "the fresh paired t a change needs"),
    ("--changes", int, 32, "states changed per iteration at most"),
    ("--trials", int, 100, "Table 1's common test trials"),
    ("--max-hold-steps", int, holding.DEFAULT_MAX_HOLD_STEPS,
     "the hold cap of the tables' tests and files, which the real robot holds by"),
    ("--envs", int, 1024, "simulations"),
    ("--threads", int, 2, "physics threads"),
)


def main(argv=None) -> int:
  parser = cli.Parser(prog=PROG, description=__doc__.split("\n\n")[1].split("\n")[0])
  parser.add_argument("--start", required=True,
                      help="the Q^g file to start from, e.g. a taught run's "
                           "qtables/qg@clock_near+teacher_seed0.npz")
  parser.add_argument("--seed", type=int, required=True,
                      help="the seed its tests take, as the run's Q^g of that seed")
  for flag, kind, default, text in _OPTIONS:
    parser.add_argument(flag, type=kind, default=default,
                        help=f"{text} (default: %(default)s)")
  parser.add_argument("--change", default="whole", choices=("first", "whole"),
                      help="what a branch changes: the save's decision alone (first), or its "
                           "state's action at every later visit too (whole) (default: "
                           "%(default)s)")
  parser.add_argument("--work", required=True, help="a new folder for the tables and tests")
  parser.add_argument("--out", default="", help="where results.json goes (default: --work)")
  options = parser.parse_args(argv)
  for flag, kind, _, _ in _OPTIONS:  # Every count is positive; --iterations may be 0.
    value = getattr(options, flag[2:].replace("-", "_"))
    if kind is int and value < (0 if flag == "--iterations" else 1):
      parser.error(f"{flag} {value}: give a positive count")
  if options.search_distance is not None and options.search_distance <= 0:
    parser.error(f"--search-distance {options.search_distance}: give a distance in metres > 0")
  if not 0 < options.gamma <= 1:
    parser.error(f"--gamma {options.gamma}: give 0 < gamma <= 1")
  if pathlib.Path(options.work).exists():
    parser.error(f"--work {options.work} exists; give a new folder (this study does not "
                 "resume, and its tables are never mixed with another's)")
  try:
    start_table(options.start)
  except (qtable_io.QTableError, ValueError) as error:
    parser.error(str(error))
  result = run(options)
  output.write(options.out or options.work, result)
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
