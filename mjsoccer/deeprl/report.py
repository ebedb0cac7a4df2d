"""A deep-RL run's test files, results.json and results.md.

results.json has `mjsoccer.train`'s layout (`results_json.write_results_json`):
the agent's row in ``methods`` (random starts), its easy-mission table in
``extra.tables["easy"]``, and in ``extra`` the training curves, control
steps, hyperparameters and wall times.
"""

from __future__ import annotations

import pathlib

from mjsoccer import atomic
from mjsoccer import files
from mjsoccer import run_folder
from mjsoccer import stats
from mjsoccer import wall_time
from mjsoccer.adapters.config import PRIVILEGED
from mjsoccer.deeprl import agents
from mjsoccer.deeprl import evaluate
from mjsoccer.deeprl import learn
from mjsoccer.deeprl.config import DeepArgs
from mjsoccer.training import results_json
from mjsoccer.training import results_md
from mjsoccer.training.results import distribution_text
from mjsoccer.training.versions import versions

DEEP_PACKAGES = ("torch", "stable-baselines3", "sb3-contrib")
"""Recorded in results.json's versions beside the run's own packages."""


def test_path(out, test: str, seed: int) -> pathlib.Path:
  return run_folder.deeprl_test_path(out, test, seed)


def test_all(args: DeepArgs, out, seed: int) -> None:
  """Every test set of ``seed``'s trained agent, each written once."""
  for test, distance in evaluate.tests(args).items():
    path = test_path(out, test, seed)
    if not path.exists():
      files.write_json_atomic(path, evaluate.test_seed(args, learn.model_path(out, seed), seed,
                                                        distance))


def _summary(args: DeepArgs, out, test: str) -> dict:
  trials = {args.row: {seed: stats.trial_results(files.read_json(test_path(out, test, seed)))
                       for seed in args.seeds}}
  return stats.summarise(trials, n_bootstrap=args.n_bootstrap, seed=args.eval_seed)


def write(args: DeepArgs, out, wall: dict) -> pathlib.Path:
  """results.json and results.md of a finished run (``wall``: its
  wall_time.json as of now); returns results.json's path."""
  out = pathlib.Path(out)
  summaries = {test: _summary(args, out, test) for test in evaluate.tests(args)}
  training = {str(seed): dict(files.read_json(learn.seed_dir(out, seed) / "done.json"),
                              curve=files.read_json(learn.seed_dir(out, seed)
                                                    / "progress.json")["curve"])
              for seed in args.seeds}
  extra = dict(
      kind="deeprl", algo=args.algo, hyperparameters=agents.hyperparameters(args),
      policy=agents.policy_name(args), training=training, wall_time=wall,
      training_cost={args.row: {seed: dict(steps=entry["control_steps"], wall_s=entry["wall_s"])
                                for seed, entry in training.items()}},
      tables={test: dict(distribution=distribution_text(distance), summary=summaries[test])
              for test, distance in evaluate.tests(args).items() if test != "main"})
  path = results_json.write_results_json(run_folder.results_path(out), summaries["main"],
                                         args=args.to_json(), versions=versions(DEEP_PACKAGES), extra=extra)
  trained = sorted({int(entry["control_steps"]) for entry in training.values()})
  atomic.write_bytes(out / "results.md", render_md(args, summaries, wall, trained).encode())
  return path


def _experience_text(asked: int, trained: list[int]) -> str:
  """The control steps each seed trained, as run (an agent learns in whole
  rollouts, so it may pass the budget asked for)."""
  if not trained:
    return f"{asked:,} control steps"
  text = (f"{trained[0]:,}" if len(trained) == 1 else f"{trained[0]:,}-{trained[-1]:,}")
  return text + " control steps" + (f" (asked: {asked:,}; the agent learns in whole rollouts)"
                                    if trained != [asked] else "")


def _privileged_training(args: DeepArgs) -> list[str]:
  """What the run's training read of the true poses, beside its observation."""
  aids = []
  if args.teacher:
    aids.append(f"it imitated the teacher `{args.teacher}` by DAgger for its first "
                f"{args.dagger_steps:,} control steps ({args.dagger_rounds} rounds)")
  if args.critic == "privileged":
    aids.append("its critic read the true poses (an asymmetric actor-critic); its actor, "
                "which is what is tested, never did")
  if args.shaping != "none":
    aids.append(f"its reward was shaped by the potential `{args.shaping}` on the true poses")
  if not aids:
    return []
  return ["**Trained with privileged information, in simulation only:** "
          + "; ".join(aids) + ".", ""]


def render_md(args: DeepArgs, summaries: dict, wall: dict, trained: list[int] = ()) -> str:
  metrics = stats.METRICS
  seeds = f"{len(args.seeds)} seed{'s' if len(args.seeds) != 1 else ''}"
  banner = results_md.smoke_banner(dict(eval_trials=args.test_trials, seeds=args.seeds))
  teacher = (["**A teacher, not a camera-only robot:** it reads the true poses of the ball, "
              "the goal and the enemy in its own frame, which exist in simulation only.", ""]
             if args.observation == PRIVILEGED else [])
  lines = [f"# {args.row}: {args.algo} on {args.observation}, trained in {args.task}", "",
           *banner, *teacher, *_privileged_training(args),
           f"{seeds} x {_experience_text(args.steps, list(trained))} of experience each, "
           + ("from easy missions moving out with success (Q^g's curriculum); " if args.curriculum
              else "from random starts; " if args.train_mission_distance is None
              else f"from easy missions within {args.train_mission_distance} m; ") +
           f"{args.test_trials} common test trials per seed, in shoot_avoid against the "
           f"paper's enemy, "
           + ("sampling its actions" if args.test_sampling else "acting deterministically")
           + (f", each action for {args.action_repeat} control steps" if args.action_repeat > 1
              else "") + f". Wall time {wall_time.text(wall)}.", ""]
  for test, distance in evaluate.tests(args).items():
    lines += [f"## {'Random starts' if distance is None else 'Easy missions'}", "",
              f"Trials: {distribution_text(distance)}.", "",
              "| agent | " + " | ".join(results_md.METRIC_NAMES[m] for m in metrics) + " |",
              "|---|" + "---|" * len(metrics)]
    entry = summaries[test][args.row]
    lines.append(f"| `{args.row}` | "
                 + " | ".join(results_md._mean_and_ci(m, entry) for m in metrics) + " |")
    lines.append("")
  return "\n".join(lines)
