"""What the batch engine's tests share: a domain whose trials say what they do, and a CPU hog.

Importable from every test folder (``pythonpath`` in pyproject.toml) and, by name, from the
worker processes the tests start (they unpickle :class:`FakeTask`), which is why it is a module
of its own and not a conftest.

"Identical trials.csv" means: the same rows in the same order with every column equal except
``planning_time_s`` (wall-clock, different on every run). The seeds are part of the comparison.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ipd_drake.evaluation import batch

# How long a "hang" trial sleeps (s): far beyond any trial budget of the tests, so that its
# outcome is "timeout" however loaded the machine is.
HANG_S = 3600.0
# The trial budget of the isolation tests (s). The other trials take milliseconds of their own
# time (the budget counts from the trial's start on its worker, after the worker's setup), so
# the outcome of each is decided with a margin of about a thousand.
BUDGET_S = 3.0

# The planar batch of the end-to-end tests: 12 trials of one synthetic participant.
PLANAR_ARGS = ["evaluate", "planar", "--participants", "synthetic_1", "--sampling", "biased",
               "--ip-method", "KF", "OO", "--trials", "6", "--seed", "5"]
PLANNED = 12


@dataclasses.dataclass(frozen=True)
class FakeKey:
    name: str
    trial: int

    def seed(self, base_seed: int) -> int:
        return int(np.random.SeedSequence([base_seed, self.trial, len(self.name)])
                   .generate_state(1)[0])


@dataclasses.dataclass
class FakeTask:
    """Trials whose name says what they do: "ok", "fail", "raise", "crash", "hang", "slow".

    "ok" trials return a TrialOutput with two artifacts (see :func:`artifacts_of`), the others a
    bare row; "badart" returns an artifact that is not bytes (the trial's error); "slow" sleeps
    ``slow_s`` and succeeds (trials to be in flight when the machinery is killed; with
    ``marker_dir`` each attempt announces itself there, see :func:`started_trials`).
    """

    base_seed: int = 0
    slow_s: float = 0.5
    # A folder where every "slow" trial announces its start (see started_trials); not part
    # of the fingerprint (it does not change results).
    marker_dir: str | None = None
    # How long a "slow" trial sleeps when an earlier attempt of it started (None: slow_s).
    retry_slow_s: float | None = None
    columns = ("name", "trial", "seed", "success", "value", "failure_reason")

    def fingerprint(self):
        return {"domain": "fake", "base_seed": self.base_seed}

    def setup(self):
        return {"pid": os.getpid()}

    def run_trial(self, state, key):
        seed = key.seed(self.base_seed)
        if key.name == "raise":
            raise RuntimeError(f"trial {key.trial} raised")
        if key.name == "crash":
            os._exit(3)
        if key.name == "hang":
            time.sleep(HANG_S)
        if key.name == "slow":
            sleep_s = self.slow_s
            if self.marker_dir is not None:
                if self.retry_slow_s is not None and any(
                        t == key.trial for t, _ in started_trials(self.marker_dir)):
                    sleep_s = self.retry_slow_s
                Path(self.marker_dir, f"{key.trial}-{os.getpid()}.started").touch()
            time.sleep(sleep_s)
        good = key.name in ("ok", "slow")
        value = float(np.random.default_rng(seed).normal())
        row = {"name": key.name, "trial": key.trial, "seed": seed, "success": good,
               "value": value if good else math.nan,
               "failure_reason": "" if good else "planner gave up"}
        if key.name == "badart":
            return batch.TrialOutput(row, {"path": "not bytes"})
        return batch.TrialOutput(row, artifacts_of(seed)) if key.name == "ok" else row

    def failure_row(self, key, reason):
        return {"name": key.name, "trial": key.trial, "seed": key.seed(self.base_seed),
                "success": False, "value": math.nan, "failure_reason": reason}


EXPECTED_OUTCOMES = {"ok": "success", "slow": "success", "fail": "failure", "raise": "error",
                     "crash": "crash", "hang": "timeout"}


def started_trials(marker_dir) -> list[tuple[int, int]]:
    """``(trial, pid of the process running it)`` of every "slow" trial started so far."""
    return sorted(tuple(int(x) for x in p.stem.split("-"))
                  for p in Path(marker_dir).glob("*.started"))


def keys_of(*names: str) -> list[FakeKey]:
    return [FakeKey(n, t) for t, n in enumerate(names)]


def artifacts_of(seed: int) -> dict[str, bytes]:
    """The artifacts of an "ok" trial: a small text and 40 kB of incompressible bytes."""
    return {"seed.txt": str(seed).encode(),
            "noise.bin": np.random.default_rng(seed).bytes(40_000)}


def check_artifacts(out_dir, keys) -> None:
    """Every "ok" trial's artifacts come back bit for bit; the other trials have none."""
    for k in keys:
        got = batch.read_artifacts(out_dir, batch.key_id(k))
        assert got == (artifacts_of(k.seed(0)) if k.name == "ok" else {}), k


def check_isolation(result, keys) -> None:
    """Every trial finished with the outcome its name says, in plan order, with its seed."""
    df = result.trials
    assert result.complete and len(df) == len(keys)
    assert list(zip(df.name, df.trial, strict=True)) == [(k.name, k.trial) for k in keys]
    assert list(df.seed) == [k.seed(0) for k in keys]
    outcomes = [batch.row_outcome(r) for r in df.to_dict("records")]
    assert outcomes == [EXPECTED_OUTCOMES[k.name] for k in keys], list(df.failure_reason)
    reasons = dict(zip(df.name, df.failure_reason, strict=False))
    if "raise" in reasons:
        assert reasons["raise"].startswith("error: RuntimeError: trial")
    if "crash" in reasons:
        assert reasons["crash"].startswith("crash: the worker process exited with code 3") or \
            "KilledWorker" in reasons["crash"]
    if "hang" in reasons:
        assert reasons["hang"] == f"timeout: exceeded the trial time budget of {BUDGET_S:g} s"
    ok = df[df.name == "ok"]
    assert ok.success.all() and np.isfinite(ok.value).all()


def assert_identical(a: Path, b: Path) -> pd.DataFrame:
    """Same rows, same order, every column but the wall-clock planning_time_s equal."""
    x, y = pd.read_csv(a), pd.read_csv(b)
    assert list(x.columns) == list(y.columns)
    deterministic = [c for c in x.columns if c != "planning_time_s"]
    pd.testing.assert_frame_equal(x[deterministic], y[deterministic], check_exact=True)
    return x


def cli(*args: str, **kwargs) -> subprocess.Popen:
    """``ipd-drake ARGS`` in a process group of its own (stdout and stderr as text pipes)."""
    return subprocess.Popen([sys.executable, "-m", "ipd_drake.cli", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, **kwargs)


def finished_in(db: Path) -> int:
    """Trials recorded in the store ``db`` so far (0 before it exists)."""
    import sqlite3

    try:
        conn = sqlite3.connect(db, timeout=5)
        try:
            return conn.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
        finally:
            conn.close()
    except sqlite3.OperationalError:  # not created yet
        return 0


def group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def wait_until(predicate, timeout: float, what: str, *, period: float = 0.05):
    """Polls ``predicate`` until it is true (returns its value) or ``timeout`` s pass."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(period)
    raise AssertionError(f"not within {timeout:g} s: {what}")


@contextlib.contextmanager
def cpu_hog(processes: int | None = None):
    """Busy-loop processes, by default one per CPU not already kept busy by the suite's other
    pytest-xdist workers (``-n 2`` on 2 CPUs: one hog beside the other worker's tests), for the
    duration of the block.

    They run at normal priority, so that the code under test competes for the CPU as on a CI
    machine at load 4-6 (here: the machine's load plus ``processes`` plus the other workers).
    """
    others = max(0, int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1") or 1) - 1)
    n = processes or max(1, len(os.sched_getaffinity(0)) - others)
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"],
                             stdin=subprocess.DEVNULL) for _ in range(n)]
    try:
        yield hogs
    finally:
        for p in hogs:
            with contextlib.suppress(ProcessLookupError):
                os.kill(p.pid, signal.SIGKILL)
            p.wait()


class DaskCluster:
    """A real Dask cluster on 127.0.0.1: a scheduler and workers as subprocesses (each in a
    process group of its own, so that a test can kill them as an operator or a crash would).

    The workers import this module (to unpickle FakeTask): the tests folder is on their
    PYTHONPATH.
    """

    def __init__(self, tmp: Path, *, workers: int = 2):
        self.tmp = Path(tmp)
        self.tmp.mkdir(parents=True, exist_ok=True)
        self.dask = str(Path(sys.executable).with_name("dask"))
        tests = str(Path(__file__).resolve().parent)
        self.env = {**os.environ, "PYTHONPATH": os.pathsep.join(
            [tests, *filter(None, [os.environ.get("PYTHONPATH")])])}
        self.scheduler = None
        self.workers = None
        self.address = ""
        self.start_scheduler()
        self.start_workers(workers)

    def _popen(self, *args: str, log: str) -> subprocess.Popen:
        with open(self.tmp / log, "ab") as out:
            return subprocess.Popen([self.dask, *args], stdout=out, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, env=self.env,
                                    start_new_session=True)

    def start_scheduler(self) -> None:
        file = self.tmp / f"scheduler-{time.monotonic_ns()}.json"
        self.scheduler = self._popen("scheduler", "--host", "127.0.0.1", "--port", "0",
                                     "--no-dashboard", "--scheduler-file", str(file),
                                     log="scheduler.log")

        def address():
            if self.scheduler.poll() is not None:
                raise AssertionError(f"the scheduler exited: {self.log('scheduler.log')}")
            try:
                import json

                return json.loads(file.read_text())["address"]
            except (OSError, ValueError, KeyError):
                return ""

        self.address = wait_until(address, 120, "the Dask scheduler wrote its address")

    def start_workers(self, n: int) -> None:
        self.workers = self._popen("worker", self.address, "--nthreads", "1", "--nworkers",
                                   str(n), "--no-dashboard", "--host", "127.0.0.1",
                                   log="workers.log")
        import distributed

        with distributed.Client(self.address, timeout=60, set_as_default=False) as client:
            client.wait_for_workers(n, timeout=180)

    def log(self, name: str) -> str:
        return (self.tmp / name).read_text(errors="replace")[-3000:]

    @staticmethod
    def _kill(proc: subprocess.Popen | None) -> None:
        if proc is None:
            return
        if group_alive(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(30)

    def kill_scheduler(self) -> None:
        self._kill(self.scheduler)

    def kill_workers(self) -> None:
        self._kill(self.workers)

    def close(self) -> None:
        self.kill_workers()
        self.kill_scheduler()
