"""The batch engine: plans the trials, runs the missing ones on an executor, stores each result
as it arrives, exports ``trials.csv``; and a progress bar."""

from __future__ import annotations

import dataclasses
import logging
import os
import time
from collections.abc import Hashable, Sequence
from pathlib import Path
from typing import Any

from ipd_drake.evaluation.batch.dask import DaskExecutor
from ipd_drake.evaluation.batch.local import InProcessExecutor, LocalExecutor, default_workers
from ipd_drake.evaluation.batch.records import (
    STORE_FILE,
    TRIALS_CSV,
    BatchError,
    BatchProgress,
    BatchTask,
    Executor,
    InfrastructureError,
    ProgressFn,
    TrialResult,
    describe,
    engine_result,
    key_id,
)
from ipd_drake.evaluation.batch.store import TrialStore

_logger = logging.getLogger(__name__)


def make_executor(*, workers: int | None = None, scheduler: str | None = None,
                  scheduler_timeout_s: float = 30.0) -> Executor:
    """The executor for ``--workers K`` / ``--scheduler ADDRESS``.

    Args:
        workers: Local worker processes (None: one per available CPU; 0: in-process).
        scheduler: A Dask scheduler address; excludes ``workers``.
        scheduler_timeout_s: How long to wait for the scheduler to answer and for a worker
            when it has none, at the start or because every worker left (s).
    """
    if scheduler is not None:
        if workers is not None:
            raise ValueError("--workers and --scheduler exclude each other (Dask workers are "
                             "started on the cluster)")
        return DaskExecutor(scheduler, connect_timeout_s=scheduler_timeout_s)
    if workers is None:
        workers = default_workers()
    if workers < 0:
        raise ValueError(f"workers must be >= 0, got {workers}")
    return InProcessExecutor() if workers == 0 else LocalExecutor(workers)


@dataclasses.dataclass
class BatchResult:
    """What :func:`run_batch` / :func:`evaluate` did.

    Attributes:
        planned: Planned trials.
        skipped: Planned trials finished by earlier runs (not run again).
        ran: Trials finished by this run.
        counts: Finished planned trials by outcome.
        elapsed_s: Wall-clock time of this run (s), worker start-up included.
        trials: The finished planned rows, in plan order (the task's columns).
        trials_csv: The exported table (None without an output folder).
    """

    planned: int
    skipped: int
    ran: int
    counts: dict[str, int]
    elapsed_s: float
    trials: Any
    trials_csv: Path | None = None

    @property
    def complete(self) -> bool:
        return self.skipped + self.ran == self.planned


def run_batch(task: BatchTask, keys: Sequence[Hashable], *, store: TrialStore,
              executor: Executor, time_budget_s: float | None = None,
              progress: ProgressFn | None = None) -> BatchResult:
    """Runs every planned trial not yet in the store; commits each result as it arrives.

    Args:
        task: The domain's trials (see :class:`BatchTask`).
        keys: The planned trial keys (dataclass instances), in export order; no duplicates.
        store: Where results go (and which trials are finished already).
        executor: Where trials run (:func:`make_executor`).
        time_budget_s: Wall-clock budget of one trial (s); None for none. Enforced by the
            local and Dask executors (not in-process).
        progress: Called once before the first trial and after every trial.

    Returns:
        A BatchResult; its ``trials`` hold the planned finished rows in plan order.

    Raises:
        BatchError: see :meth:`TrialStore.open`; the per-worker setup failed; the store
            cannot be written.
        InfrastructureError: the executor's machinery failed (e.g. the Dask scheduler is
            lost); the trials in flight are not recorded, the message says how to resume.
    """
    if time_budget_s is not None and not time_budget_s > 0:
        raise ValueError(f"time_budget_s must be > 0 or None, got {time_budget_s}")
    from ipd_drake.evaluation.bounds import MAX_PLANNED_TRIALS

    if len(keys) > MAX_PLANNED_TRIALS:
        raise BatchError(f"{len(keys)} planned trials, more than one batch holds "
                         f"({MAX_PLANNED_TRIALS}); split the study into several batches")
    ids = [key_id(k) for k in keys]
    store.set_plan(ids)
    finished = store.finished_ids()
    todo = [(kid, k) for kid, k in zip(ids, keys, strict=True) if kid not in finished]
    skipped = len(ids) - len(todo)
    counts = store.counts()
    state = {"ran": 0}
    if skipped:
        _logger.info(f"resuming: {skipped} of {len(ids)} trials already finished")
    if progress is not None:
        progress(BatchProgress(skipped, len(ids), dict(counts), skipped))

    def on_result(result: TrialResult) -> None:
        try:
            store.record(result)
        except BatchError:  # the store cannot be written (disk full): stop, trials are kept
            raise
        except (TypeError, ValueError) as e:  # a row that JSON cannot hold: the trial's error
            result = engine_result(task, result.key_id, result.key, "error",
                                    f"its row cannot be stored ({describe(e)})",
                                    elapsed_s=result.elapsed_s, worker=result.worker)
            store.record(result)
        state["ran"] += 1
        counts[result.outcome] = counts.get(result.outcome, 0) + 1
        if progress is not None:
            progress(BatchProgress(skipped + state["ran"], len(ids), dict(counts), skipped,
                                   result))

    t0 = time.perf_counter()
    _logger.info(f"running {len(todo)} trial(s) on {getattr(executor, 'name', executor)}")
    try:
        executor.run(task, todo, on_result, time_budget_s=time_budget_s)
    except InfrastructureError as e:
        raise InfrastructureError(_resume_hint(e, store), in_flight=e.in_flight) from None
    return BatchResult(len(ids), skipped, state["ran"], store.counts(),
                       time.perf_counter() - t0, store.to_dataframe())


def evaluate(task: BatchTask, keys: Sequence[Hashable], *,
             out_dir: str | os.PathLike | None, workers: int | None = None,
             scheduler: str | None = None, resume: bool = False, overwrite: bool = False,
             time_budget_s: float | None = None, progress: ProgressFn | None = None,
             executor: Executor | None = None,
             scheduler_timeout_s: float = 30.0) -> BatchResult:
    """Opens the store in ``out_dir``, runs the batch, exports ``trials.csv``.

    Args:
        task, keys, time_budget_s, progress: as for :func:`run_batch`.
        out_dir: Output folder (``trials.db``, ``trials.csv``); None keeps results in memory.
        workers, scheduler: as for :func:`make_executor` (ignored when ``executor`` is given).
        resume: Continue the batch stored in ``out_dir`` (skip its finished trials).
        overwrite: Discard a batch stored in ``out_dir``.
        executor: An executor to use instead of ``workers`` / ``scheduler``.
        scheduler_timeout_s: as for :func:`make_executor`.

    Raises:
        BatchError: see :meth:`TrialStore.open`; the per-worker setup failed; ``out_dir`` holds
            no store but a ``trials.csv`` this tool did not write (and not ``overwrite``).
    """
    if out_dir is not None and not overwrite:
        _check_new_folder(Path(out_dir))
    if executor is None:
        executor = make_executor(workers=workers, scheduler=scheduler,
                                 scheduler_timeout_s=scheduler_timeout_s)
    db = Path(out_dir) / STORE_FILE if out_dir is not None else None
    with TrialStore.open(db, fingerprint=task.fingerprint(), columns=task.columns,
                         resume=resume, overwrite=overwrite) as store:
        result = run_batch(task, keys, store=store, executor=executor,
                           time_budget_s=time_budget_s, progress=progress)
        if out_dir is not None:
            result.trials_csv = store.export_csv(Path(out_dir) / TRIALS_CSV)
    return result


def _check_new_folder(out: Path) -> None:
    """A folder without a store may not hold a ``trials.csv`` of the user's (ipd_drake.outputs):
    the export would replace it."""
    from ipd_drake.outputs import GENERATOR, written_by_this_tool

    csv = out / TRIALS_CSV
    if not (out / STORE_FILE).exists() and csv.is_file() and not written_by_this_tool(csv):
        raise BatchError(f"{out}: {TRIALS_CSV} there was not written by {GENERATOR}; use "
                         "another output folder, or --overwrite to replace it")


def _resume_hint(e: InfrastructureError, store: TrialStore) -> str:
    """The message of ``e`` with what was kept and how to go on."""
    lost = (f"the {e.in_flight} trial(s) in flight were not recorded; " if e.in_flight
            else "")
    if store.path is None:
        return f"{e}; {lost}run the batch again"
    return (f"{e}; {lost}the {store.num_finished()} finished trial(s) are kept in "
            f"{store.path}: run the same command with --resume to continue")


class TqdmProgress:
    """A progress bar (stderr) with ETA and counts by outcome; a :data:`ProgressFn`.

    Use as a context manager, or call :meth:`close` at the end.
    """

    def __init__(self, desc: str = "trials", **tqdm_kwargs):
        self.desc = desc
        self.kwargs = tqdm_kwargs
        self.bar = None

    def __call__(self, p: BatchProgress) -> None:
        if self.bar is None:
            from tqdm import tqdm

            # No monitor thread: Python's cyclic garbage collector may run in any thread, and a
            # pydrake object collected there while the main thread is inside Drake aborted a
            # process once (a collision checker's query in the main thread).
            tqdm.monitor_interval = 0
            self.bar = tqdm(total=p.total, initial=p.done, desc=self.desc, unit="trial",
                            smoothing=0.05, **self.kwargs)
        self.bar.set_postfix({k: v for k, v in p.counts.items() if v}, refresh=False)
        self.bar.update(p.done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()

    def __enter__(self) -> TqdmProgress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
