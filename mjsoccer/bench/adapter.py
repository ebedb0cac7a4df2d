"""The deep-RL adapter's speed against the batched trainer's, interleaved.

  python -m mjsoccer.bench --adapter

Round by round it times the tabular training loop (`speed._time_trainer`,
learning Q^c with replay) and `mjsoccer.adapters.gym_vector.SoccerVectorEnv`
stepped with random actions (no agent: the adapter's own cost), each
observation in turn, at the same task, simulations and threads. It prints
each one's control steps/s per round and the medians of the ratios
(adapter over trainer); the target is at least `RATIO_TARGET`.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from mjsoccer.perception.pipeline import DEFAULT_IMAGE_HEIGHT
from mjsoccer.perception.pipeline import DEFAULT_IMAGE_WIDTH

RATIO_TARGET = 0.7
OBSERVATIONS = ("state", "features")


def adapter_seconds_per_step(task: str, observation: str, steps: int, num_envs: int,
                             threads: int, seed: int) -> float:
  """Seconds per control step of the adapter with random actions."""
  from mjsoccer.adapters.gym_vector import SoccerVectorEnv
  env = SoccerVectorEnv(task, num_envs, observation=observation, nthread=threads)
  env.reset(seed=seed)
  actions = np.random.default_rng(seed).integers(9, size=(max(steps // num_envs, 1), num_envs))
  for row in actions[:20]:  # Warm-up.
    env.step(row)
  start = time.perf_counter()
  for row in actions:
    env.step(row)
  elapsed = time.perf_counter() - start
  env.close()
  return elapsed / (len(actions) * num_envs)


def run(task: str = "shoot_avoid", steps: int = 40_000, num_envs: int = 128, threads: int = 2,
        rounds: int = 3, seed: int = 0) -> dict:
  from mjsoccer.bench import speed
  rates: dict[str, list[float]] = {"trainer": [], **{o: [] for o in OBSERVATIONS}}
  for _ in range(rounds):
    rates["trainer"].append(1 / speed._time_trainer(task, steps, num_envs, threads, DEFAULT_IMAGE_WIDTH,
                                                    DEFAULT_IMAGE_HEIGHT, seed))
    for observation in OBSERVATIONS:
      rates[observation].append(1 / adapter_seconds_per_step(task, observation, steps, num_envs,
                                                             threads, seed))
  ratios = {o: statistics.median(a / t for a, t in zip(rates[o], rates["trainer"]))
            for o in OBSERVATIONS}
  return {"task": task, "num_envs": num_envs, "threads": threads, "steps": steps,
          "rounds": rounds,
          "steps_per_s": {name: [round(r, 1) for r in values] for name, values in rates.items()},
          "adapter_over_trainer": {o: round(r, 3) for o, r in ratios.items()},
          "target_min": RATIO_TARGET,
          "met": all(r >= RATIO_TARGET for r in ratios.values())}
