"""The orbit policy's stochastic shadow: a memoryless, stochastic S^g policy.

`state_policy.OrbitPolicy` reads only S^g but keeps a 2-value memory. Its
shadow forgets the memory: in each S^g state it draws an action from the
orbit policy's action frequencies there, counted over the decisions of the
trials the orbit policy won (states it never met in a won trial take the
hand-written memoryless table's action). In the states where the orbit's
memory matters ("ball lost to one side, goal lost": drive on in one phase,
turn back in the next) the draw gives blind legs of random length, which
no deterministic table can; the shadow is the memoryless ceiling's reference
row (docs/learning.md, section 11).

The shipped table (`orbit_shadow.npz`) was fitted by

  python -m mjsoccer.baselines.shadow --trials 1024 --seed 777 \\
      --out mjsoccer/baselines/orbit_shadow.npz

on the batched `shoot` task from random starts; its arrays record the fit.
"""

from __future__ import annotations

import pathlib

import numpy as np

from mjsoccer import cli
from mjsoccer.baselines import state_policy
from mjsoccer.learners import holding
from mjsoccer.perception import states
from mjsoccer.tasks import NUM_ACTIONS

SHIPPED = pathlib.Path(__file__).with_name("orbit_shadow.npz")
FIT_TIME_LIMIT_STEPS = 1000

PROG = "python -m mjsoccer.baselines.shadow"


def play(make, trials: int, seed: int, *, task: str = "shoot", perception_config=None,
         nthread: int = 1, record: bool = False):
  """Trials 0..trials-1 (placed by ``[seed, t]``) of fresh ``make()`` S^g
  policies on the batched simulator, from random starts; returns the
  outcomes and, if ``record``, each trial's (state, action) decisions."""
  from mjsoccer.rollout import greedy
  from mjsoccer.tasks.batched_env import BatchedVectorEnv
  if trials < 1:
    raise ValueError(f"trials={trials} must be >= 1")
  env = BatchedVectorEnv(task, min(128, trials), seed=[seed, 1], nthread=nthread,
                         perception_config=perception_config)
  policies: list = [None] * env.num_envs
  trial_of = np.full(env.num_envs, -1)
  decisions: dict[int, list] = {}

  def on_start(index, trial):
    policies[index] = make()
    trial_of[index] = trial
    decisions[trial] = []

  def decide(all_states, decision, ids):
    chosen = []
    for index in ids.tolist():
      state = int(all_states["g"][index])
      action = policies[index](state)
      if record:
        decisions[int(trial_of[index])].append((state, action))
      chosen.append(action)
    return np.array(chosen, np.int64)

  outcomes = greedy.run_common_trials(
      env, key="g", decide=decide, trials=trials, seed=seed,
      max_hold_steps=holding.DEFAULT_MAX_HOLD_STEPS, time_limit_steps=FIT_TIME_LIMIT_STEPS,
      on_start=on_start)
  return outcomes, ([decisions[t] for t in range(trials)] if record else None)


def won_decision_counts(outcomes, decisions) -> np.ndarray:
  """(319, 9) counts of the (state, action) decisions of the won trials."""
  counts = np.zeros((states.N_STATES_G, NUM_ACTIONS))
  for outcome, made in zip(outcomes, decisions):
    if outcome.success:
      for state, action in made:
        counts[state, action] += 1
  return counts


def fit_shadow(trials: int, seed: int, nthread: int = 1,
               perception_config=None) -> tuple[np.ndarray, dict]:
  """(319, 9) action probabilities per S^g state, and the fit's figures."""
  outcomes, decisions = play(state_policy.OrbitPolicy, trials, seed, nthread=nthread,
                             perception_config=perception_config, record=True)
  counts = won_decision_counts(outcomes, decisions)
  probabilities = np.eye(NUM_ACTIONS)[state_policy.memoryless_table()]
  seen = counts.sum(axis=1) > 0
  probabilities[seen] = counts[seen] / counts[seen].sum(axis=1, keepdims=True)
  figures = dict(trials=trials, seed=seed, goals=sum(o.success for o in outcomes),
                 states_seen=int(seen.sum()), decisions=int(counts.sum()))
  return probabilities, figures


def check_probabilities(probabilities) -> np.ndarray:
  probabilities = np.asarray(probabilities, float)
  if probabilities.shape != (states.N_STATES_G, NUM_ACTIONS):
    raise ValueError(f"a shadow is a ({states.N_STATES_G}, {NUM_ACTIONS}) table of action "
                     f"probabilities; got shape {probabilities.shape}")
  if (probabilities < 0).any() or not np.allclose(probabilities.sum(axis=1), 1.0):
    raise ValueError("a shadow's rows must be probabilities: non-negative, summing to 1")
  return probabilities


def load_shadow(path: str | pathlib.Path = SHIPPED) -> np.ndarray:
  """The probabilities stored at ``path`` (the shipped fit by default)."""
  path = pathlib.Path(path)
  if not path.exists():
    raise FileNotFoundError(f"no shadow table at {path}; fit one with "
                            "`python -m mjsoccer.baselines.shadow --out PATH`")
  with np.load(path) as data:
    return check_probabilities(data["probabilities"])


class ShadowPolicy:
  """Draws each decision's action from its state's row of ``probabilities``."""

  def __init__(self, probabilities: np.ndarray, rng: np.random.Generator):
    self.probabilities = check_probabilities(probabilities)
    self._cumulative = np.cumsum(self.probabilities, axis=1)
    self.rng = rng

  def reset(self) -> None:
    pass

  def __call__(self, state_g: int) -> int:
    row = self._cumulative[state_g]
    return int(min(np.searchsorted(row, self.rng.random() * row[-1], side="right"),
                   NUM_ACTIONS - 1))


def main(argv=None) -> None:
  parser = cli.Parser(prog=PROG, description=__doc__.split("\n\n")[0])
  parser.add_argument("--trials", type=int, default=1024, help="orbit-policy trials to count")
  parser.add_argument("--seed", type=int, default=777, help="trial t is placed by [seed, t]")
  parser.add_argument("--out", default=str(SHIPPED), help="the .npz to write")
  args = parser.parse_args(argv)
  probabilities, figures = fit_shadow(args.trials, args.seed)
  from mjsoccer import files
  files.write_npz_atomic(pathlib.Path(args.out), probabilities=probabilities,
                         **{k: np.asarray(v) for k, v in figures.items()})
  print(figures)


if __name__ == "__main__":
  main()
