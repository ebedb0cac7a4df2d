"""Probe: learn a stochastic memoryless S^g policy by policy gradient with a
Q critic (`shoot`, batched, random starts).

Each decision's return is credited in time: G_i = R * gamma^(steps from
decision i to the goal), 0 for a trial that misses. The critic Q(s, a) is
the every-visit Monte-Carlo estimate of G (eq. 4 with the return as target);
the policy is eq. 6 over a preference table theta, moved along the
all-actions policy gradient theta(s, b) += beta * pi(b|s) (Q(s, b) - V(s)),
V(s) = sum_b pi(b|s) Q(s, b), at every state visited (or, with ``sample``,
REINFORCE with the baseline V: theta(s, .) += beta (G - V(s)) (e_a - pi)).

  python -m mjsoccer.studies.policy_gradient --steps 1600000 --eval-every 200000 \
      --alpha 0.05 --beta 0.05 --gamma 0.998 --mode natural \
      [--seed 0] [--starts lem] [--init zero] [--warmup 0] [--time-limit 600] [--entropy 0]

Measured (docs/learning.md, section 12): from a uniform policy nothing is
learned from random starts in 1.6M steps; started at the orbit's shadow
(39 %), natural-gradient steps of 0.3 or 0.05 destroy it (4-11 %), steps
of 0.005 or 0.001 keep it (37-49 %).

--mode: all, natural or sample; --starts: lem (easy missions [8]), mix (half
random starts, half missions at a uniform 0.35-2 m) or random; --init: zero,
hand, shadow or a Q-table file (`initial_preferences`); --warmup: control
steps of critic-only learning before the policy moves; --time-limit: control
steps of a training trial (600 by default; test trials have 1000);
--entropy: the weight of an entropy bonus in the natural-gradient step (0:
none). The learned preferences and critic are saved beside the results as
``<name>.npz`` (``theta``, ``q``).
"""

from __future__ import annotations

import io
import pathlib
import time
import types

import numpy as np

from mjsoccer import atomic
from mjsoccer import paper
from mjsoccer.learners import exploration
from mjsoccer.learners import holding
from mjsoccer.perception import states
from mjsoccer.rollout import greedy
from mjsoccer.rollout import loop
from mjsoccer.studies import output
from mjsoccer.tasks import NUM_ACTIONS
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.tasks.vector import TrialStart
from mjsoccer.training import curriculum as curriculum_lib

N = states.N_STATES_G
REWARD = paper.REWARD_GOAL
MODES = ("all", "natural", "sample")
STARTS = ("lem", "mix", "random")
EVAL_SEED = 9000


def softmax(theta):
  """The policy of preferences ``theta`` (rows): eq. 6 at temperature 1."""
  return exploration.boltzmann_rows(theta, 1.0)


def evaluate(theta, trials, seed, rng):
  env = BatchedVectorEnv("shoot", min(128, trials), seed=[seed, 1], nthread=2)

  def decide(all_states, decision, ids):
    return exploration.sample_actions(softmax(theta[decision[ids]]), rng)

  outcomes = greedy.run_common_trials(env, key="g", decide=decide, trials=trials, seed=seed,
                                      max_hold_steps=holding.DEFAULT_MAX_HOLD_STEPS,
                                      time_limit_steps=1000)
  return 100.0 * np.mean([o.success for o in outcomes])


def initial_preferences(init):
  """Zeros (uniform eq. 6), or log-probabilities of a table with 25 % random
  actions: the hand-written memoryless table ("hand") or a Q-table's greedy
  actions (a path to a `qtable_io` file)."""
  if init == "zero":
    return np.zeros((N, NUM_ACTIONS))
  if init == "shadow":
    from mjsoccer.baselines import shadow
    return np.log(0.95 * shadow.load_shadow() + 0.05 / NUM_ACTIONS)
  if init == "hand":
    from mjsoccer.baselines import state_policy
    actions = state_policy.memoryless_table()
  else:
    from mjsoccer.learners import qtable_io
    actions = qtable_io.load_qtable(init).values.argmax(axis=1)
  pi = np.full((N, NUM_ACTIONS), 0.25 / NUM_ACTIONS)
  pi[np.arange(N), actions] += 0.75
  return np.log(pi)


def learn(options) -> tuple[list[dict], np.ndarray, np.ndarray]:
  """The evaluation rows along learning, the preferences and the critic."""
  steps, eval_every, seed = options.steps, options.eval_every, options.seed
  alpha, beta, gamma, mode = options.alpha, options.beta, options.gamma, options.mode
  starts, warmup, entropy = options.starts, options.warmup, options.entropy
  rng = np.random.default_rng([seed, 11])
  theta = initial_preferences(options.init)
  q = np.zeros((N, NUM_ACTIONS))
  env = BatchedVectorEnv("shoot", options.num_envs, seed=[seed, 2], nthread=2)
  trial_counter = iter(range(10**9))
  made = [[] for _ in range(env.num_envs)]
  runner_box = []
  recent = []

  curriculum = curriculum_lib.Curriculum(distance=0.35)
  lem = types.SimpleNamespace(mission_window=20, mission_threshold=0.5, mission_step=0.25)

  def next_trial(index):
    made[index] = []
    if starts == "random":
      distance = None
    elif starts == "mix":  # Half random starts, half missions at 0.35-2 m.
      distance = None if rng.random() < 0.5 else float(rng.uniform(0.35, 2.0))
    else:
      distance = curriculum.start(index, lem)
    return TrialStart(seed=[seed, 5, next(trial_counter)], mission_distance=distance)

  def decide(all_states, decision, ids):
    s = decision[ids]
    a = exploration.sample_actions(softmax(theta[s]), rng)
    t = runner_box[0].trial_steps[ids]
    for index, si, ai, ti in zip(ids.tolist(), s.tolist(), a.tolist(), t.tolist()):
      made[index].append((si, ai, ti))
    return a

  def on_trial_end(index, outcome):
    recent.append(outcome.success)
    curriculum.record(index, outcome.success, lem)
    if not made[index]:
      return
    s, a, t = (np.array(v) for v in zip(*made[index]))
    g = REWARD * gamma ** (outcome.steps - t) if outcome.success else np.zeros(len(s))
    pi = softmax(theta[s])
    v = (pi * q[s]).sum(axis=1)
    if runner_box[0].total_steps < warmup:
      pass  # Policy evaluation only: the critic first learns the initial policy's Q.
    elif mode == "sample":
      advantage = g - v
      grad = -pi * advantage[:, None]
      grad[np.arange(len(s)), a] += advantage
      np.add.at(theta, s, beta * grad)
    elif mode == "natural":  # The natural gradient of a tabular softmax: the advantage itself,
      # minus an entropy bonus's (Williams & Peng 1991): c (log pi - E log pi).
      log_pi = np.log(pi)
      bonus = entropy * (log_pi - (pi * log_pi).sum(axis=1, keepdims=True))
      np.add.at(theta, s, beta * (q[s] - v[:, None] - bonus))
    else:  # all-actions
      np.add.at(theta, s, beta * pi * (q[s] - v[:, None]))
    np.add.at(q, (s, a), alpha * (g - q[s, a]))

  runner = loop.TrialRunner(env, key="g", decide=decide, next_trial=next_trial,
                            on_trial_end=on_trial_end,
                            max_hold_steps=holding.DEFAULT_MAX_HOLD_STEPS,
                            time_limit_steps=options.time_limit)
  runner_box.append(runner)
  start = time.monotonic()
  done = 0
  rows = [dict(steps=0, eval_rate=round(evaluate(theta, options.eval_trials, EVAL_SEED, rng), 1))]
  while done < steps:
    done += eval_every
    runner.run(until_steps=done)
    rate = evaluate(theta, options.eval_trials, EVAL_SEED + done // eval_every, rng)
    pi = softmax(theta)
    rows.append(dict(steps=runner.total_steps,
                     train_rate=round(100 * float(np.mean(recent)), 1) if recent else None,
                     trials=len(recent), distance=curriculum.distance, eval_rate=round(rate, 1),
                     mean_max_pi=round(float(pi.max(1).mean()), 3),
                     seconds=round(time.monotonic() - start)))
    recent.clear()
  return rows, theta, q


def main(argv=None) -> int:
  parser = output.parser("policy_gradient", __doc__)
  parser.add_argument("--steps", type=int, required=True, help="control steps of learning")
  parser.add_argument("--eval-every", type=int, required=True, help="control steps between tests")
  parser.add_argument("--alpha", type=float, required=True, help="the critic's learning rate")
  parser.add_argument("--beta", type=float, required=True, help="the policy's step")
  parser.add_argument("--gamma", type=float, required=True, help="discount per control step")
  parser.add_argument("--mode", required=True, choices=MODES, help="the policy step")
  parser.add_argument("--seed", type=int, default=0, help="seed of the learning and its tests")
  parser.add_argument("--starts", default="lem", choices=STARTS, help="training starts")
  parser.add_argument("--init", default="zero",
                      help="zero, hand, shadow or a Q-table file: the initial policy")
  parser.add_argument("--warmup", type=int, default=0,
                      help="control steps of critic-only learning first")
  parser.add_argument("--time-limit", type=int, default=600, help="training trial steps")
  parser.add_argument("--entropy", type=float, default=0.0,
                      help="entropy bonus weight of the natural step")
  parser.add_argument("--num-envs", type=int, default=128, help="simulations in the batch")
  parser.add_argument("--eval-trials", type=int, default=256, help="random-start test trials")
  options = parser.parse_args(argv)
  rows, theta, q = learn(options)
  name = f"pg_{options.mode}_{options.starts}_{options.seed}"
  buffer = io.BytesIO()
  np.savez(buffer, theta=theta, q=q)
  atomic.write_bytes(pathlib.Path(options.out) / f"{name}.npz", buffer.getvalue())
  output.write(options.out, dict(vars(options), rows=rows), f"{name}.json")
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
