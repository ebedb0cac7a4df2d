"""Speed benchmark: ``python -m mjsoccer.bench`` prints JSON.

For one task (default ``shoot_avoid``) at one robot-camera size it measures:

* ``env_steps_per_s``: control steps per second of the dm_control env, with
  physics, the enemy, rendering and perception (random actions);
* ``bare_limit_steps_per_s``: the same model with no env machinery: the
  physics substeps in one ``mj_step`` call plus one ``mujoco.Renderer``
  render per step;
* ``env_over_bare``: the ratio of the two per-step times (1.0 is the limit);
* ``dm_control_render_steps_per_s``: dm_control's default pixel path,
  ``physics.render`` at the same size, with the same substeps;
* ``perception_ms_per_frame``: segmentation, features and quantisation alone;
* ``projected_env_steps_per_s``: the same dm_control env with
  ``state_source="projected"``: states from geometry, no render;
* ``batched``: the training simulator (``--sim batched``) at ``--num-envs``
  simulations on ``--threads`` threads: ``trainer_steps_per_s`` is the whole
  training loop (physics, projected states, rewards, held actions, Boltzmann
  choices and Q updates with the default replay, `mjsoccer.rollout.loop`)
  learning Q^c, ``bare_steps_per_s`` is ``mujoco.batch.Batch.step`` alone on
  the same model, N and threads, the two alternating in `BATCHED_ROUNDS`
  rounds, and ``trainer_over_bare`` the median of the rounds' ratios of
  rates; ``single_mjdata_steps_per_s`` is one MjData for reference.

``--adapter`` measures instead the deep-RL adapter (`mjsoccer.adapters`)
against the batched trainer, interleaved round by round (`mjsoccer.bench.adapter`).

``--sweep`` measures instead the throughput of a small sweep (`mjsoccer.sweep`)
with 1 and 2 local workers and on a local Ray with 2 CPUs, and the ratios.

``--compare-trainer COMMIT`` times instead this checkout's batched trainer
against that commit's, interleaved round by round, each in its own process
(`mjsoccer.bench.trainer_compare`)::

  python -m mjsoccer.bench --compare-trainer f15b6c3 --rounds 5 --batched-steps 20000

``--compare-models REF`` times instead the bare physics of today's model
against another, ``REF``: a git commit of this checkout (its ``models/``) or
a folder with ``field.xml`` and ``robot.xml``. The two alternate round by
round (``--rounds``), one MjData and then a batch of ``--num-envs`` on
``--threads``, with the same placements and motor commands; it prints each
one's control steps/s and the ratio (today's over REF's), per round and
their median, so a noisy machine weighs on both alike::

  python -m mjsoccer.bench --compare-models f15b6c3

The rendered env and its bare limit alternate in `RENDER_ROUNDS` chunks; the
ratio is the median of the chunks' ratios.

Targets on the 2-core CPU machine: ``env_over_bare <= 1.1``,
``env_steps_per_s >= 500``, ``trainer_steps_per_s >= 5000`` and
``trainer_over_bare >= 0.85``.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time

import mjsoccer
from mjsoccer import cli
from mjsoccer import tasks
from mjsoccer.bench import rounds as rounds_lib
from mjsoccer.perception.pipeline import DEFAULT_IMAGE_HEIGHT
from mjsoccer.perception.pipeline import DEFAULT_IMAGE_WIDTH

ENV_TARGET_STEPS_PER_S = 500
RATIO_TARGET = 1.1
RENDER_ROUNDS = 7  # Alternating chunks of the rendered env and its bare limit.
TRAINER_TARGET_STEPS_PER_S = 5000
TRAINER_RATIO_TARGET = 0.85


def _time_env(task: str, steps: int, width: int, height: int, seed: int,
              state_source: str = "rendered") -> float:
  import numpy as np
  env = tasks.load(task, seed=seed, image_width=width, image_height=height,
                   state_source=state_source)
  rng = np.random.default_rng(seed)
  env.reset()
  actions = rng.integers(0, tasks.NUM_ACTIONS, size=steps).astype(np.int32)
  start = time.perf_counter()
  for action in actions:
    if env.step(action).last():
      env.reset()
  elapsed = time.perf_counter() - start
  env.physics.close_renderers()
  return elapsed / steps


def _bare_model(task: str):
  import mujoco

  from mjsoccer.bench import batched as batched_bench
  model = batched_bench.scene_model(task)
  return model, mujoco.MjData(model)


class _BareLimit:
  """The rendered env's floor: the model's substeps in one ``mj_step`` and one
  ``mujoco.Renderer`` render of the robot camera per control step."""

  def __init__(self, task: str, width: int, height: int):
    import mujoco

    from mjsoccer.tasks import model as names
    from mjsoccer.tasks.physics import vertical_fov_deg
    self.model, self.data = _bare_model(task)
    self.camera = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, names.ROBOT_CAMERA)
    self.model.cam_fovy[self.camera] = vertical_fov_deg(width, height)
    self.renderer = mujoco.Renderer(self.model, height, width)
    for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION,
                 mujoco.mjtRndFlag.mjRND_SKYBOX):
      self.renderer.scene.flags[flag] = 0
    mujoco.mj_forward(self.model, self.data)

  def time(self, steps: int) -> float:
    import mujoco

    from mjsoccer.tasks import soccer
    substeps = soccer.substeps_for(self.model.opt.timestep)
    start = time.perf_counter()
    for _ in range(steps):
      mujoco.mj_step(self.model, self.data, substeps)
      self.renderer.update_scene(self.data, camera=self.camera)
      self.renderer.render()
    return (time.perf_counter() - start) / steps

  def close(self) -> None:
    self.renderer.close()


class _RenderedEnv:
  """The rendered dm_control env stepped by random actions, in chunks."""

  def __init__(self, task: str, width: int, height: int, seed: int):
    import numpy as np
    self.env = tasks.load(task, seed=seed, image_width=width, image_height=height)
    self.env.reset()
    self.rng = np.random.default_rng(seed)

  def time(self, steps: int) -> float:
    import numpy as np
    actions = self.rng.integers(0, tasks.NUM_ACTIONS, size=steps).astype(np.int32)
    start = time.perf_counter()
    for action in actions:
      if self.env.step(action).last():
        self.env.reset()
    return (time.perf_counter() - start) / steps

  def close(self) -> None:
    self.env.physics.close_renderers()


def _time_rendered_against_bare(task: str, steps: int, width: int, height: int, seed: int,
                                rounds: int | None = None) -> tuple[float, float, list[float]]:
  """(env, bare) seconds per step, the medians over ``rounds`` chunks of
  ``steps / rounds`` steps in which the two alternate (the order swapping each
  round, so a machine whose speed drifts weighs on both alike), and the
  chunks' ratios env / bare."""
  rounds = RENDER_ROUNDS if rounds is None else rounds
  env, bare = _RenderedEnv(task, width, height, seed), _BareLimit(task, width, height)
  chunk = max(steps // rounds, 10)
  env.time(10), bare.time(10)  # Warm-up: the renderers' first frames.
  timed = rounds_lib.alternate(rounds, {"env": lambda _: env.time(chunk),
                                        "bare": lambda _: bare.time(chunk)})
  env_s, bare_s = timed["env"], timed["bare"]
  env.close(), bare.close()
  ratios = [e / b for e, b in zip(env_s, bare_s)]
  return statistics.median(env_s), statistics.median(bare_s), ratios


def _time_dm_control_render(task: str, steps: int, width: int, height: int) -> float:
  from mjsoccer.tasks import model as names
  from mjsoccer.tasks import soccer
  physics = soccer.make_physics(tasks.TASK_KINDS[task])
  physics.configure_robot_camera(width, height)
  substeps = soccer.substeps_for(physics.model.opt.timestep)
  start = time.perf_counter()
  for _ in range(steps):
    physics.step(substeps)
    physics.render(height=height, width=width, camera_id=names.ROBOT_CAMERA)
  return (time.perf_counter() - start) / steps


def trainer(task: str, num_envs: int, threads: int, seed: int,
            width: int = DEFAULT_IMAGE_WIDTH, height: int = DEFAULT_IMAGE_HEIGHT):
  """(runner, learner): the batched training loop learning one table in
  ``task`` (Q^g in shoot, Q^r in avoid, scratch's Q^c in shoot_avoid)."""
  import numpy as np

  from mjsoccer.perception.states import STATE_SPACE_SIZES
  from mjsoccer.rollout import loop
  from mjsoccer.tasks import batched_env
  from mjsoccer.tasks.vector import TrialStart
  from mjsoccer.training import config
  from mjsoccer.training import factories
  from mjsoccer.training import jobs
  args = config.TrainArgs(num_envs=num_envs, sim_threads=threads)
  name = {"shoot": "qg", "avoid": "qr", "shoot_avoid": "scratch"}[task]
  job = jobs.TABLE_JOBS[name]
  env = batched_env.BatchedVectorEnv(task, num_envs, seed=seed, nthread=threads,
                                     image_width=width, image_height=height)
  n_states = STATE_SPACE_SIZES[job.space]
  learner = factories.make_learner(args, name, np.zeros((n_states, tasks.NUM_ACTIONS)),
                            np.random.default_rng(seed))
  rng = np.random.default_rng(seed + 1)
  runner = loop.TrialRunner(
      env, key=job.space, decide=lambda states, decision, ids: learner.choose(decision[ids], rng, envs=ids),
      next_trial=lambda index: TrialStart(), on_trial_end=lambda index, outcome: None,
      max_hold_steps=args.max_hold_steps, time_limit_steps=args.train_time_limit_steps,
      learner=learner, rewards=loop.REWARDS[job.rewards])
  return runner, learner


def warm_up(runner) -> int:
  """Runs a trainer a little (the replay buffer fills); its steps so far."""
  runner.run(until_steps=runner.env.num_envs * 20)
  return runner.total_steps


def _time_trainer(task: str, steps: int, num_envs: int, threads: int, width: int,
                  height: int, seed: int) -> float:
  """Seconds per control step of the batched training loop learning one table."""
  runner, _ = trainer(task, num_envs, threads, seed, width, height)
  warmed = warm_up(runner)
  start = time.perf_counter()
  runner.run(budget=warmed + steps)
  elapsed = time.perf_counter() - start
  return elapsed / (runner.total_steps - warmed)


BATCHED_ROUNDS = 7
"""Alternating rounds of the trainer and the bare batch in `run_batched`."""


def trainer_against_bare(task: str, steps: int, num_envs: int, threads: int, seed: int,
                         rounds: int = BATCHED_ROUNDS, width: int = DEFAULT_IMAGE_WIDTH,
                         height: int = DEFAULT_IMAGE_HEIGHT) -> dict:
  """The trainer and bare `Batch.step` on the same task, N and threads, in
  ``rounds`` alternating rounds of ``steps / rounds`` control steps each (the
  order swapping each round, so a drifting machine weighs on both alike):
  each one's median control steps/s and the median of the rounds' ratios."""
  from mjsoccer.bench import batched as batched_bench
  runner, _ = trainer(task, num_envs, threads, seed, width, height)
  warm_up(runner)
  sims = batched_bench._placed_batch(task, num_envs, threads, seed)
  batched_bench._time_bare(sims, batched_bench._random_actions(
      seed, batched_bench.WARMUP_STEPS, num_envs))
  chunk = max(steps // rounds, num_envs)

  def time_trainer(_) -> float:
    before = runner.total_steps
    start = time.perf_counter()
    runner.run(until_steps=before + chunk)
    return (runner.total_steps - before) / (time.perf_counter() - start)

  def time_bare(round_index) -> float:
    actions = batched_bench._random_actions(seed + round_index, chunk // num_envs, num_envs)
    return num_envs / batched_bench._time_bare(sims, actions)

  timed = rounds_lib.alternate(rounds, {"trainer": time_trainer, "bare": time_bare})
  trainer_rates, bare_rates = timed["trainer"], timed["bare"]
  ratios = [t / b for t, b in zip(trainer_rates, bare_rates)]
  return {"trainer_steps_per_s": round(statistics.median(trainer_rates), 1),
          "bare_steps_per_s": round(statistics.median(bare_rates), 1),
          "trainer_over_bare": round(statistics.median(ratios), 3),
          "trainer_over_bare_per_round": [round(r, 3) for r in ratios]}


def run_batched(task: str = "shoot_avoid", steps: int = 100_000, num_envs: int = 128,
                threads: int = 2, width: int = DEFAULT_IMAGE_WIDTH,
                height: int = DEFAULT_IMAGE_HEIGHT, seed: int = 0) -> dict:
  """The batched simulator's measurements."""
  from mjsoccer.bench import batched as batched_bench
  from mjsoccer.bench import stages
  timed = trainer_against_bare(task, steps, num_envs, threads, seed, width=width,
                               height=height)
  ratio = timed["trainer_over_bare"]
  trainer_rate = timed["trainer_steps_per_s"]
  return {
      "num_envs": num_envs, "threads": threads, "steps": steps, **timed,
      # Where a trainer step goes, in a second run with each stage timed.
      "trainer_stages": stages.measure(task, max(steps // 2, num_envs), num_envs, threads, seed),
      "single_mjdata_steps_per_s": round(batched_bench.single_data_steps_per_s(task, 2000), 1),
      "targets": {"trainer_steps_per_s_min": TRAINER_TARGET_STEPS_PER_S,
                  "trainer_over_bare_min": TRAINER_RATIO_TARGET,
                  "rate_met": trainer_rate >= TRAINER_TARGET_STEPS_PER_S,
                  "ratio_met": ratio >= TRAINER_RATIO_TARGET},
  }


def run(task: str = "shoot_avoid", steps: int = 2000, width: int | None = None,
        height: int | None = None, seed: int = 0, batched_steps: int = 100_000,
        num_envs: int = 128, threads: int = 2) -> dict:
  """Runs every measurement and returns the report as a dict."""
  from mjsoccer.bench import perception as bench_perception
  defaults = tasks.TaskOptions()
  width = width or defaults.image_width
  height = height or defaults.image_height
  env_s, bare_s, ratios = _time_rendered_against_bare(task, steps, width, height, seed)
  projected_s = _time_env(task, steps * 2, width, height, seed, state_source="projected")
  dm_s = _time_dm_control_render(task, max(steps // 4, 50), width, height)
  perception_s = bench_perception.time_perception(width=width, height=height,
                                                  repeats=steps)
  env_rate = 1 / env_s
  ratio = statistics.median(ratios)
  return {
      "task": task, "image_size": [width, height], "steps": steps,
      "env_steps_per_s": round(env_rate, 1),
      "bare_limit_steps_per_s": round(1 / bare_s, 1),
      "env_over_bare": round(ratio, 3),
      "env_over_bare_per_round": [round(r, 3) for r in ratios],
      "dm_control_render_steps_per_s": round(1 / dm_s, 1),
      "perception_ms_per_frame": round(perception_s * 1e3, 4),
      "projected_env_steps_per_s": round(1 / projected_s, 1),
      "batched": run_batched(task, batched_steps, num_envs, threads, width, height, seed),
      "targets": {"env_over_bare_max": RATIO_TARGET,
                  "env_steps_per_s_min": ENV_TARGET_STEPS_PER_S,
                  "ratio_met": ratio <= RATIO_TARGET,
                  "rate_met": env_rate >= ENV_TARGET_STEPS_PER_S},
      "machine": {"python": platform.python_version(), "processor": platform.machine(),
                  "mujoco_gl": __import__("os").environ.get("MUJOCO_GL"),
                  "mjsoccer": mjsoccer.__version__},
  }


def resolve_models(reference: str, stack) -> str:
  """A folder holding ``reference``'s field.xml and robot.xml: ``reference``
  itself when it is such a folder, else a git commit of the checkout that
  holds the package's models (written into a temporary folder of ``stack``)."""
  import pathlib
  import subprocess
  import tempfile

  from mjsoccer.tasks import model as names
  folder = pathlib.Path(reference)
  if folder.is_dir():
    missing = [f for f in ("field.xml", "robot.xml") if not (folder / f).is_file()]
    if missing:
      raise ValueError(f"--compare-models {reference}: the folder lacks {', '.join(missing)}; "
                       "give a folder with field.xml and robot.xml, or a git commit")
    return str(folder)
  checkout = pathlib.Path(str(names.models_dir())).resolve().parent
  target = pathlib.Path(stack.enter_context(tempfile.TemporaryDirectory()))
  for filename in ("field.xml", "robot.xml"):
    shown = subprocess.run(["git", "-C", str(checkout), "show", f"{reference}:models/{filename}"],
                           capture_output=True, text=True)
    if shown.returncode:
      raise ValueError(f"--compare-models {reference}: neither a folder nor a commit whose "
                       f"models/{filename} git can show in {checkout} "
                       f"({shown.stderr.strip() or 'git failed'}); give a folder with "
                       "field.xml and robot.xml, or a commit of this checkout")
    (target / filename).write_text(shown.stdout)
  return str(target)


def main(argv=None) -> int:
  parser = cli.Parser(prog="python -m mjsoccer.bench", description=__doc__,
                      formatter_class=argparse.RawDescriptionHelpFormatter)
  parser.add_argument("--task", default="shoot_avoid", choices=tasks.TASKS,
                      help="task to time (default: shoot_avoid)")
  parser.add_argument("--steps", type=int, default=2000, help="control steps to time")
  parser.add_argument("--width", type=int, default=None,
                      help="robot camera width (px); default: the tasks' default")
  parser.add_argument("--height", type=int, default=None,
                      help="robot camera height (px); default: the tasks' default")
  parser.add_argument("--seed", type=int, default=0, help="seed of the timed episodes' placements")
  parser.add_argument("--batched-steps", type=int, default=100_000,
                      help="control steps to time the batched trainer")
  parser.add_argument("--num-envs", type=int, default=128, help="simulations per batch")
  parser.add_argument("--threads", type=int, default=2, help="physics threads of the batch")
  parser.add_argument("--adapter", action="store_true",
                      help="time the deep-RL adapter (random actions) against the batched "
                           "trainer, interleaved; prints the ratios (target >= 0.7)")
  parser.add_argument("--sweep", action="store_true",
                      help="measure sweep throughput (1, 2 local workers; Ray on 2 CPUs)")
  parser.add_argument("--sweep-runs", type=int, default=4, help="runs of the --sweep sweep")
  parser.add_argument("--compare-models", metavar="COMMIT_OR_FOLDER", default=None,
                      help="time today's model against another (a git commit or a folder "
                           "with field.xml and robot.xml), interleaved; prints the ratio")
  parser.add_argument("--compare-trainer", metavar="COMMIT", default=None,
                      help="time this checkout's batched trainer against a commit's, "
                           "interleaved (--batched-steps each round); prints the ratio")
  parser.add_argument("--rounds", type=int, default=9,
                      help="alternating rounds of --compare-models (--steps control steps "
                           "each) or --compare-trainer")
  args = parser.parse_args(argv)
  if args.compare_trainer is not None:
    import contextlib

    from mjsoccer.bench import trainer_compare
    if args.rounds < 1 or args.batched_steps < 10 * args.num_envs:
      parser.error("--rounds must be positive and --batched-steps at least 10 x --num-envs")
    with contextlib.ExitStack() as stack:
      try:
        reference = trainer_compare.unpack_commit(args.compare_trainer, stack)
      except ValueError as error:
        parser.error(str(error))
      report = trainer_compare.compare_trainers(
          reference, args.task, args.batched_steps, args.rounds, args.num_envs, args.threads,
          args.seed)
    report["reference"] = args.compare_trainer
    print(json.dumps(report, indent=2))
    return 0
  if args.compare_models is not None:
    import contextlib

    from mjsoccer.bench import batched as batched_bench
    if args.rounds < 1 or args.steps < 10:
      parser.error("--rounds must be positive and --steps at least 10")
    with contextlib.ExitStack() as stack:
      try:
        reference = resolve_models(args.compare_models, stack)
      except ValueError as error:
        parser.error(str(error))
      report = batched_bench.compare_models(
          reference, None, task=args.task, steps=args.steps, rounds=args.rounds,
          num_envs=args.num_envs, nthread=args.threads, seed=args.seed)
    report["reference"] = args.compare_models
    print(json.dumps(report, indent=2))
    return 0
  if args.adapter:
    from mjsoccer.bench import adapter as adapter_bench
    print(json.dumps(adapter_bench.run(args.task, args.batched_steps, args.num_envs,
                                       args.threads, rounds=args.rounds, seed=args.seed),
                     indent=2))
    return 0
  if args.sweep:
    if args.sweep_runs < 1:
      parser.error(f"--sweep-runs {args.sweep_runs} must be positive")
    from mjsoccer.bench import sweep as sweep_bench
    print(json.dumps(sweep_bench.bench_sweep(args.sweep_runs), indent=2))
    return 0
  if args.steps < 10:
    parser.error(f"--steps {args.steps} is too few to time; use at least 10")
  if args.batched_steps < 10 * args.num_envs or args.num_envs < 1 or args.threads < 1:
    parser.error("--batched-steps must be at least 10 x --num-envs, and --num-envs and "
                 "--threads positive")
  print(json.dumps(run(args.task, args.steps, args.width, args.height, args.seed,
                       args.batched_steps, args.num_envs, args.threads), indent=2))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
