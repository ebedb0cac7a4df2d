"""DAgger: a camera-only student imitates a privileged teacher on the states it visits.

Ross et al. 2011; Chen et al. 2019 (*Learning by Cheating*). The teacher
is a deep-RL run on the true poses (``--observation privileged``); the
student's observation is its own (the camera's features or one-hot states)
with the true poses appended (`mjsoccer.adapters.config.AdapterConfig.with_privileged`),
which only the teacher's labels and the student's critic read
(`mjsoccer.deeprl.asymmetric`).

Each of ``dagger_rounds`` rounds drives the simulations for its share of
``dagger_steps`` control steps. At every step each simulation takes the
teacher's action with probability beta (1 in the first round, falling
linearly to 0 in the last) and the student's otherwise; either way the
teacher's action probabilities on the true poses are recorded beside the
student's own observation. After each round the student is trained on
everything recorded so far, by cross-entropy to the teacher's probabilities
(policy distillation: Rusu et al. 2016), a recurrent student on its
sequences from the memory it had when they were recorded.

What is random (beta's draws, the teacher's and the student's sampling, the
minibatches) is drawn from generators seeded by ``[seed, round]``.
"""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np
import torch

from mjsoccer.deeprl import agents
from mjsoccer.deeprl import evaluate
from mjsoccer.deeprl.config import DeepArgs
from mjsoccer.deeprl.config import read_run_args

SEQUENCE_STEPS = 32
"""A recurrent student learns on sequences of this many steps."""
EPOCHS = 4
BATCH_SEQUENCES = 64
LEARNING_RATE = 1e-3


def teacher_model(args: DeepArgs, seed: int):
  """The teacher of ``args`` for training seed ``seed``: its run's agent of
  the same seed, checked to read the true poses."""
  from mjsoccer.deeprl import learn
  folder = pathlib.Path(args.teacher)
  try:
    teacher_args = read_run_args(folder)
  except ValueError as error:
    raise ValueError(f"teacher {error}; train one with python -m mjsoccer.deeprl "
                     "--observation privileged") from None
  if teacher_args.observation != "privileged" or teacher_args.algo != "ppo":
    raise ValueError(f"teacher {args.teacher!r} is {teacher_args.algo} on "
                     f"{teacher_args.observation}; a teacher is ppo on privileged")
  if teacher_args.task != args.task:
    raise ValueError(f"teacher {args.teacher!r} learned task {teacher_args.task!r}; the "
                     f"student learns {args.task!r}")
  path = learn.model_path(folder, seed)
  if not (learn.seed_dir(folder, seed) / "done.json").exists():
    raise ValueError(f"teacher {args.teacher!r} has no finished seed {seed} ({path}); "
                     f"train it with --seeds {seed},")
  return agents.load_model(teacher_args, path, env=None)


@dataclasses.dataclass
class Recording:
  """What the rounds recorded, in time-major chunks of `SEQUENCE_STEPS`:
  the student's observations (chunks, steps, envs, features), the teacher's
  probabilities (chunks, steps, envs, 9), episode starts (chunks, steps,
  envs), and a recurrent student's memory at each chunk's start."""
  observations: list
  targets: list
  starts: list
  memories: list


def _probabilities(model, observations: np.ndarray) -> np.ndarray:
  return evaluate.action_probabilities(model.policy, observations)[0]


class Student:
  """A student acting step by step, a recurrent one's memory carried for
  each of ``num_envs`` simulations."""

  def __init__(self, model, num_envs: int):
    self.model = model
    self.recurrent = hasattr(model.policy, "lstm_actor")
    if self.recurrent:
      lstm = model.policy.lstm_actor
      self.memory = (torch.zeros(lstm.num_layers, num_envs, lstm.hidden_size),
                     torch.zeros(lstm.num_layers, num_envs, lstm.hidden_size))

  def memory_now(self):
    return tuple(m.clone() for m in self.memory) if self.recurrent else None

  def probabilities(self, observations: np.ndarray, starts: np.ndarray,
                    ids: np.ndarray | None = None) -> np.ndarray:
    """The student's action probabilities on the observations of simulations
    ``ids`` (all, if None), their episode ``starts``; their memory advances."""
    if not self.recurrent:
      return _probabilities(self.model, observations)
    where = slice(None) if ids is None else ids
    hidden, cell = self.memory
    probabilities, (hidden[:, where], cell[:, where]) = evaluate.action_probabilities(
        self.model.policy, observations, (hidden[:, where], cell[:, where]), starts)
    return probabilities


def collect(env, student: Student, teacher, own_columns: int, steps: int, beta: float,
            rng: np.random.Generator, recording: Recording, budget) -> None:
  """Drives ``env`` (an SB3 VecEnv of student observations with the true
  poses appended) for ``steps`` control steps, recording into ``recording``."""
  n = env.num_envs
  obs = env.reset()
  starts = np.ones(n, np.float32)
  chunk = None
  until = budget.control_steps + steps
  step = 0
  while budget.control_steps < until:
    if step % SEQUENCE_STEPS == 0:
      if chunk is not None:
        _close_chunk(recording, chunk)
      chunk = dict(observations=[], targets=[], starts=[], memory=student.memory_now())
    taught = _probabilities(teacher, obs[:, own_columns:])
    own = student.probabilities(obs, starts)
    use_teacher = rng.random(n) < beta
    actions = np.where(use_teacher, evaluate.sample_actions(taught, rng.random(n)),
                       evaluate.sample_actions(own, rng.random(n)))
    chunk["observations"].append(obs[:, :own_columns].copy())
    chunk["targets"].append(taught)
    chunk["starts"].append(starts.copy())
    obs, _, dones, infos = env.step(actions)
    starts = dones.astype(np.float32)
    budget.add(sum(info["control_steps"] for info in infos))
    step += 1
  if chunk is not None and len(chunk["observations"]) == SEQUENCE_STEPS:
    _close_chunk(recording, chunk)


def _close_chunk(recording: Recording, chunk: dict) -> None:
  recording.observations.append(np.stack(chunk["observations"]))
  recording.targets.append(np.stack(chunk["targets"]))
  recording.starts.append(np.stack(chunk["starts"]))
  recording.memories.append(chunk["memory"])


def fit(model, recording: Recording, privileged_columns: int, rng: np.random.Generator) -> float:
  """`EPOCHS` passes of cross-entropy to the teacher over ``recording``;
  returns the last pass's mean loss."""
  policy = model.policy
  recurrent = hasattr(policy, "lstm_actor")
  optimizer = torch.optim.Adam([p for name, p in policy.named_parameters()
                                if _is_actor(name)], lr=LEARNING_RATE)
  # Every (chunk, env) pair is one sequence.
  pairs = [(c, e) for c in range(len(recording.observations))
           for e in range(recording.observations[c].shape[1])]
  loss_value = float("nan")
  for _ in range(EPOCHS):
    order = rng.permutation(len(pairs))
    losses = []
    for begin in range(0, len(order), BATCH_SEQUENCES):
      batch = [pairs[i] for i in order[begin:begin + BATCH_SEQUENCES]]
      obs = torch.as_tensor(np.stack([recording.observations[c][:, e] for c, e in batch], 1))
      target = torch.as_tensor(np.stack([recording.targets[c][:, e] for c, e in batch], 1))
      starts = torch.as_tensor(np.stack([recording.starts[c][:, e] for c, e in batch], 1))
      log_probs = _log_probabilities(policy, obs, starts, recurrent,
                                     [recording.memories[c] for c, _ in batch], [e for _, e in batch],
                                     privileged_columns)
      loss = -(target * log_probs).sum(dim=-1).mean()
      optimizer.zero_grad()
      loss.backward()
      torch.nn.utils.clip_grad_norm_(policy.parameters(), 0.5)
      optimizer.step()
      losses.append(float(loss.detach()))
    loss_value = float(np.mean(losses))
  return loss_value


def _mean_entropy(targets: list) -> float:
  """The teacher's mean entropy over the recorded steps: the least the
  imitation loss (a cross-entropy) can be, reached where the student's
  probabilities are the teacher's."""
  probabilities = np.concatenate([t.reshape(-1, t.shape[-1]) for t in targets])
  return float(-(probabilities * np.log(np.clip(probabilities, 1e-12, 1.0))).sum(axis=1).mean())


def _is_actor(name: str) -> bool:
  return "value_net" not in name and "critic" not in name


def _log_probabilities(policy, obs, starts, recurrent, memories, envs, privileged_columns):
  """The student's log-probabilities on (steps, sequences, features) ``obs``."""
  steps, sequences = obs.shape[:2]
  padded = torch.cat([obs, torch.zeros(steps, sequences, privileged_columns)], dim=2)
  flat = padded.reshape(steps * sequences, -1)
  if not recurrent:
    return policy.get_distribution(flat).distribution.logits.reshape(steps, sequences, -1)
  hidden = torch.cat([m[0][:, e:e + 1] for m, e in zip(memories, envs)], dim=1)
  cell = torch.cat([m[1][:, e:e + 1] for m, e in zip(memories, envs)], dim=1)
  # The library's sequence layout: sequence-major, then time.
  features = padded.swapaxes(0, 1).reshape(sequences * steps, -1)
  episode_starts = starts.swapaxes(0, 1).reshape(-1)
  latent, _ = policy._process_sequence(features, (hidden, cell), episode_starts, policy.lstm_actor)
  latent = policy.mlp_extractor.forward_actor(latent)
  logits = policy._get_action_dist_from_latent(latent).distribution.logits
  return logits.reshape(sequences, steps, -1).swapaxes(0, 1)


class _Counter:
  def __init__(self):
    self.control_steps = 0

  def add(self, steps: int) -> None:
    self.control_steps += int(steps)


def train(args: DeepArgs, model, env, seed: int, own_columns: int,
          privileged_columns: int) -> dict:
  """The DAgger phase of seed ``seed``'s student ``model`` on ``env``: its
  control steps, and each round's beta, imitation loss (the cross-entropy to
  the teacher's probabilities) and the teacher's entropy (the least that loss
  can be)."""
  teacher = teacher_model(args, seed)
  recording = Recording([], [], [], [])
  counter = _Counter()
  rounds = []
  for index in range(args.dagger_rounds):
    beta = 1.0 - index / max(1, args.dagger_rounds - 1)
    rng = np.random.default_rng([seed, index])
    env.seed(int(np.random.SeedSequence([seed, DAGGER_SEED_OFFSET + index])
                 .generate_state(1)[0]))
    share = (args.dagger_steps * (index + 1)) // args.dagger_rounds - counter.control_steps
    student = Student(model, env.num_envs)  # Each round's simulations start afresh.
    collect(env, student, teacher, own_columns, share, beta, rng, recording, counter)
    if not recording.observations:
      raise ValueError(f"dagger_steps={args.dagger_steps} is too few for {args.dagger_rounds} "
                       f"DAgger rounds: a round's {share} control steps hold no whole sequence "
                       f"of {SEQUENCE_STEPS} decisions in each of the {env.num_envs} "
                       "simulations; give more dagger_steps, or fewer rounds or simulations")
    loss = fit(model, recording, privileged_columns, rng)
    rounds.append(dict(beta=round(beta, 4), control_steps=counter.control_steps,
                       imitation_loss=round(loss, 5),
                       teacher_entropy=round(_mean_entropy(recording.targets), 5)))
  return dict(control_steps=counter.control_steps, rounds=rounds)


DAGGER_SEED_OFFSET = 1_000_000
"""Round r's simulations are seeded by [seed, DAGGER_SEED_OFFSET + r], apart
from the RL chunks' [seed, chunk]."""
