"""A deep-RL agent on the rendered camera, beside its test on projected perception.

  python -m mjsoccer.studies.rendered_check --run RUN --seed 1 --trials 100

Training and the run's own tests perceive by projection (the batched
simulator: what the camera would see, computed from the poses). This study
plays the run's agent of ``--seed`` on the same common trials (random starts,
or easy missions with ``--test easy``) with every image rendered by MuJoCo
and segmented by `mjsoccer.perception`, as on the real robot's video, and
prints both shoot rates and their difference. Its outcomes per trial go to
``--out`` if given.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib

from mjsoccer import cli
from mjsoccer import files
from mjsoccer import run_folder
from mjsoccer.adapters.gym_vector import make_inner_env
from mjsoccer.deeprl import agents
from mjsoccer.deeprl import evaluate
from mjsoccer.deeprl import learn
from mjsoccer.deeprl.config import read_run_args
from mjsoccer.studies import output
from mjsoccer.training import evaluation

RENDERED_ENVS = 8
"""Rendered simulations stepped together (each keeps its own renderer)."""


def check(run: str, seed: int, trials: int, test: str = "main") -> dict:
  """The agent of ``run``'s ``seed`` on ``trials`` common trials of ``test``,
  rendered, beside the run's own projected test of the same trials."""
  args = read_run_args(run)
  if args.observation not in ("state", "onehot", "features"):
    raise ValueError(f"{run!r} acts on {args.observation!r}: only the camera's states and "
                     "features are projected in training, so only they can be re-tested rendered")
  distances = evaluate.tests(args)
  if test not in distances:
    raise ValueError(f"test {test!r}: the run has {', '.join(distances)}")
  projected_path = run_folder.deeprl_test_path(run, test, seed)
  if not projected_path.exists():
    raise ValueError(f"{run!r} has no {test} test of seed {seed}; finish the run first")
  projected = files.read_json(projected_path)[:trials]
  model = agents.load_model(args, learn.model_path(run, seed), env=None)
  config = dataclasses.replace(evaluate.test_config(args, min(RENDERED_ENVS, trials)),
                               rendered=True)
  env = make_inner_env(config, seed=[args.eval_seed, seed, evaluation.TIE_SALT])
  outcomes = evaluate.play(args, model, config, env, trials=trials,
                           placement_seed=args.eval_seed, distance=distances[test])
  env.close()
  rendered = [dataclasses.asdict(o) for o in outcomes]

  def rate(found):
    counted = output.rate(sum(o["success"] for o in found), len(found))
    return dict(shoot_rate=counted["rate"], ci95=counted["ci95"])

  both = sum(p["success"] and r["success"] for p, r in zip(projected, rendered))
  return dict(run=run, seed=seed, test=test, trials=len(rendered), projected=rate(projected),
              rendered=rate(rendered),
              difference_points=round(rate(rendered)["shoot_rate"]
                                      - rate(projected)["shoot_rate"], 1),
              scored_in_both=both, outcomes=rendered)


def main(argv=None) -> None:
  parser = cli.Parser(prog="python -m mjsoccer.studies.rendered_check",
                      description=__doc__.split("\n\n")[0])
  parser.add_argument("--run", required=True, help="a finished deep-RL run folder")
  parser.add_argument("--seed", type=int, default=0, help="the training seed to re-test")
  parser.add_argument("--trials", type=int, default=100, help="common trials (the first ones)")
  parser.add_argument("--test", default="main", help="main (random starts) or easy")
  parser.add_argument("--out", default="", help="a JSON file for the figures and outcomes")
  options = parser.parse_args(argv)
  try:
    found = check(options.run, options.seed, options.trials, options.test)
  except ValueError as error:
    parser.error(str(error))
  if options.out:
    files.write_json_atomic(pathlib.Path(options.out), found)
  print(json.dumps({k: v for k, v in found.items() if k != "outcomes"}, indent=1))


if __name__ == "__main__":
  main()
