"""The run's job graph and its processes: which tables and tests a run needs
(`plan`), each a resumable job; workers that run them in dependency order and
die with their parent; the refusal of a folder made with other arguments."""

from __future__ import annotations

import concurrent.futures
import ctypes
import dataclasses
import multiprocessing
import multiprocessing.managers
import os
import pathlib
import queue
import signal

from tqdm import tqdm

from mjsoccer import files
from mjsoccer import run_folder
from mjsoccer.learners import decisions
from mjsoccer.training import evaluation
from mjsoccer.training import jobs
from mjsoccer.training import samples
from mjsoccer.training import selfplay
from mjsoccer.training import tables
from mjsoccer.training.config import LEARNED_ENEMY
from mjsoccer.training.config import RESUMABLE_DIFFERENCES
from mjsoccer.training.config import TEACHER_ROW
from mjsoccer.training.config import TrainArgs

# Arguments that may differ between a run and its resumption.


@dataclasses.dataclass(frozen=True)
class Job:
  kind: str  # "table", "taught" (a taught design's teacher or student), "eval", "gap"
  # (the transfer-gap copy), "reference" or "samples"
  name: str  # qg, qr, learn, scratch, a method, or a reference policy
  seed: int
  steps: int
  needs: tuple[tuple[str, int], ...] = ()
  test: str = "main"  # The test set of an eval, gap or reference job.
  source: str | None = None  # A gap job's states: "rendered" or "projected".

  @property
  def id(self) -> str:
    if self.kind in ("table", "taught"):
      return f"{self.name}/seed{self.seed}"
    if self.kind == "reference":
      return f"reference/{self.test}/{self.name}"
    if self.kind == "samples":
      return f"samples/{self.name}"
    kind = self.kind if self.source is None else f"{self.kind}_{self.source}"
    return f"{kind}/{self.test}/{self.name}/seed{self.seed}"


def _enemy_needs(args: TrainArgs, seed: int) -> tuple[tuple[str, int], ...]:
  """The learned enemy's self-play, where the run's enemy is learned."""
  return ((jobs.SELFPLAY_JOB, seed),) if args.enemy_mode == LEARNED_ENEMY else ()


def _method_needs(args: TrainArgs, method: str, seed: int) -> tuple[tuple[str, int], ...]:
  """The tables a method's policy of `seed` is built from (``method@design``:
  that design's), and the enemy it plays."""
  base, design = decisions.split_job(method)
  tables = (((method, seed),) if base in args.learned_methods
            else ((decisions.with_design("qg", design), seed), ("qr", seed)))
  return tables + _enemy_needs(args, seed)


def eval_need(test: str, method: str) -> str:
  """The name under which a job needs ``method``'s test ``test`` (of a seed)."""
  return f"eval/{test}/{method}"


def _finished_key(job: Job) -> tuple[str, int] | None:
  """What a finished job provides to the jobs that need it."""
  if job.kind in ("table", "taught"):
    return (job.name, job.seed)
  if job.kind == "eval":
    return (eval_need(job.test, job.name), job.seed)
  return None


def plan(args: TrainArgs) -> list[Job]:
  """Every job of the run, in an order that respects their needs; the
  shortest (the tests) come last, so the two workers finish together."""
  planned = []
  if args.taught_designs:  # The longest jobs first: the teachers, then their students.
    for seed in args.seeds:
      planned.append(Job("taught", "teacher", seed, args.teacher_steps))
    for seed in args.seeds:
      planned.append(Job("taught", "student", seed, args.student_steps,
                         needs=(("teacher", seed),)))
  for seed in args.seeds:
    planned.append(Job("table", "qg", seed, args.qg_steps))
    planned.append(Job("table", "qr", seed, args.qr_steps))
  if args.enemy_mode == LEARNED_ENEMY:
    for seed in args.seeds:
      planned.append(Job("table", jobs.SELFPLAY_JOB, seed,
                      2 * args.selfplay_rounds * args.selfplay_steps,
                      needs=(("qg", seed), ("qr", seed))))
  for design in args.memory_designs:  # Each design's own Q^g; Q^r is shared.
    for seed in args.seeds:
      if decisions.is_taught(design):  # Its student read through the design's states.
        planned.append(Job("table", decisions.with_design("qg", design), seed,
                           (args.student_table_rounds + 1) * args.student_table_trials
                           * args.train_time_limit_steps, needs=(("student", seed),)))
      else:
        planned.append(Job("table", decisions.with_design("qg", design), seed, args.qg_steps))
  for design in args.states:
    for seed in args.seeds:
      for method in args.learned_methods:
        qg = decisions.with_design("qg", design)
        planned.append(Job("table", decisions.with_design(method, design), seed, args.coord_steps,
                        needs=((qg, seed), ("qr", seed)) + _enemy_needs(args, seed)))
  eval_steps = args.eval_trials * args.time_limit_steps  # An upper bound: failures run out.
  for test in evaluation.tests_run(args):
    for policy in args.reference_rows:
      planned.append(Job("reference", policy, 0, eval_steps, test=test,
                      needs=_enemy_needs(args, args.seeds[0])))
  if args.sample_trials:  # The report's recordings, in the workers, after their tests.
    for method in args.recorded_methods:
      seed = args.seeds[0]
      planned.append(Job("samples", method, seed,
                         len(samples.OUTCOMES) * args.sample_trials * args.time_limit_steps,
                         needs=tuple((eval_need(test, method), seed)
                                     for test in evaluation.tests_run(args))))
  for seed in args.seeds:
    for row in args.teacher_rows:  # The teacher of the seed, on the same trials.
      for test in evaluation.tests_run(args):
        planned.append(Job("eval", row, seed, eval_steps, needs=(("teacher", seed),), test=test))
    for method in args.all_methods:
      needs = _method_needs(args, method, seed)
      for test in evaluation.tests_run(args):
        planned.append(Job("eval", method, seed, eval_steps, needs=needs, test=test))
      if method == evaluation.TRANSFER_METHOD and seed == args.seeds[0] and args.gap_trials:
        for source in ("rendered", "projected"):
          planned.append(Job("gap", method, seed, args.gap_trials * args.time_limit_steps,
                          needs=needs, test=evaluation.gap_test(args), source=source))
  return planned


def die_with_parent(parent_pid: int | None = None) -> None:
  """Worker initialiser: a worker must not outlive a killed parent (Linux).

  A spawned worker runs this only after starting Python and importing
  mjsoccer, seconds in which its parent may already have been killed;
  given the parent's pid, a worker that finds itself orphaned exits.
  """
  try:
    ctypes.CDLL("libc.so.6").prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
  except OSError:
    pass
  if parent_pid is not None and os.getppid() != parent_pid:
    os._exit(ORPHANED_EXIT)  # The parent died before the line above could guard it.
  signal.signal(signal.SIGINT, signal.SIG_IGN)  # The parent handles Ctrl-C.


ORPHANED_EXIT = 3
"""Exit status of a worker whose parent died before it started."""


def worker_pool(workers: int) -> concurrent.futures.ProcessPoolExecutor:
  """``workers`` spawned processes that die with this one (`die_with_parent`)."""
  return concurrent.futures.ProcessPoolExecutor(
      max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
      initializer=die_with_parent, initargs=(os.getpid(),))


def needs_taught_runner(job: Job) -> bool:
  """Whether ``job`` trains or tests a deep agent of a taught design, which
  the run's ``taught_runner`` does (`mjsoccer.deeprl.taught.run_job`)."""
  return (job.kind == "taught" or (job.kind == "table" and jobs.is_taught_table(job.name))
          or (job.kind == "eval" and job.name == TEACHER_ROW))


def _run_job(args: TrainArgs, job: Job, updates, taught_runner=None) -> str:
  def progress(steps, figures):
    updates.put((job.id, steps, figures))
  if needs_taught_runner(job):
    taught_runner(args, job.kind, job.name, job.seed, job.test, progress)
  elif job.kind == "table" and job.name == jobs.SELFPLAY_JOB:
    selfplay.train_selfplay(args, job.seed, progress)
  elif job.kind == "table":
    tables.train_table(args, job.name, job.seed, progress)
  elif job.kind == "reference":
    evaluation.evaluate_reference(args, job.name, job.test, progress)
  elif job.kind == "samples":
    samples.record_samples(args, job.name, job.seed)
  else:
    evaluation.evaluate(args, job.name, job.seed, progress, test=job.test, gap_source=job.source)
  return job.id


def _done(args: TrainArgs, job: Job) -> bool:
  if job.kind == "taught":
    return jobs.taught_agent_done(args.out, job.name, job.seed)
  if job.kind == "table":
    return jobs.table_job_done(args.out, job.name, job.seed)
  if job.kind == "reference":
    return run_folder.reference_path(args.out, job.name, job.test).exists()
  if job.kind == "samples":
    return samples.recorded(args, job.name)
  return run_folder.eval_path(args.out, job.name, job.seed, job.test, job.source).exists()


def check_resumable(args: TrainArgs) -> None:
  files.check_resumable(pathlib.Path(args.out) / "args.json", args.to_json(),
                        RESUMABLE_DIFFERENCES, "a run", defaults=TrainArgs().to_json())


def stop_workers(pool: concurrent.futures.ProcessPoolExecutor) -> None:
  """Terminates a pool's worker processes now (their checkpoints stay)."""
  for process in list(getattr(pool, "_processes", {}).values()):
    process.terminate()


def run_jobs(args: TrainArgs, jobs: list[Job], echo, taught_runner=None) -> None:
  """Runs the jobs not yet done, ``args.workers`` at a time, each when its needs
  are; ``taught_runner(args, kind, name, seed, test, progress)`` runs the deep
  agents' jobs of taught designs (it lives above this layer, with the deep
  extra: `mjsoccer.deeprl.taught.run_job`)."""
  pending = [job for job in jobs if not _done(args, job)]
  finished = {_finished_key(job) for job in jobs if _done(args, job)} - {None}
  if not pending:
    return
  if taught_runner is None and any(needs_taught_runner(job) for job in pending):
    raise ValueError(f"states={','.join(args.taught_designs)}: a taught design trains deep "
                     "agents, which this caller cannot run; use python -m mjsoccer.train")
  # The progress queue's server process, which must die with this one too.
  manager = multiprocessing.managers.SyncManager(ctx=multiprocessing.get_context("spawn"))
  manager.start(die_with_parent, (os.getpid(),))
  updates = manager.Queue()
  total = sum(job.steps for job in pending)
  bar = tqdm(total=total, desc="training and testing", unit="step", dynamic_ncols=True,
             file=echo, mininterval=1.0, smoothing=0.05)
  progress: dict[str, int] = {}
  figures: dict[str, dict] = {}
  running: dict[concurrent.futures.Future, Job] = {}
  pool = worker_pool(args.workers)
  try:
    while pending or running:
      for job in list(pending):
        if len(running) >= args.workers:
          break
        if all(need in finished for need in job.needs):
          pending.remove(job)
          running[pool.submit(_run_job, args, job, updates, taught_runner)] = job
      if not running:
        raise RuntimeError(f"jobs {[j.id for j in pending]} wait on jobs that cannot run")
      done, _ = concurrent.futures.wait(running, timeout=0.5,
                                        return_when=concurrent.futures.FIRST_COMPLETED)
      _drain(updates, progress, figures, bar)
      ended = []
      for future in done:
        job = running.pop(future)
        future.result()  # Re-raises a worker's error here.
        bar.update(max(job.steps - progress.get(job.id, 0), 0))
        progress[job.id] = job.steps
        if _finished_key(job) is not None:
          finished.add(_finished_key(job))
        ended.append(job)
      show_progress(bar, ended, list(running.values()), figures, echo)
  except BaseException:
    stop_workers(pool)  # The others' last checkpoints stay for a resume.
    raise
  finally:
    pool.shutdown(wait=True, cancel_futures=True)
    bar.close()
    manager.shutdown()


def show_progress(bar, ended: list[Job], running: list[Job], figures: dict[str, dict],
                  echo) -> None:
  """The bar's figures become the running jobs' alone, then each ended job's
  line is printed: the bar tqdm redraws under it shows no finished job."""
  live = {job.id: figures.get(job.id, {}) for job in running}
  bar.set_postfix_str(" | ".join(f"{k} {v}" for k, v in live.items()), refresh=False)
  for job in ended:
    bar.write(f"done: {job.id} {figures.get(job.id, '')}", file=echo)


def _drain(updates, progress, figures, bar) -> None:
  while True:
    try:
      job_id, steps, live = updates.get_nowait()
    except queue.Empty:
      return
    bar.update(max(steps - progress.get(job_id, 0), 0))
    progress[job_id] = max(steps, progress.get(job_id, 0))
    figures[job_id] = live
