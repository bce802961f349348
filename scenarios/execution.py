"""Running many independent tasks: a local process pool (default) or a Dask distributed cluster.

A *task* is ``(key, payload)``; the work is a module-level function named ``"module:function"``
called as ``fn(payload) -> small dict``. The function writes its (large) results itself, straight
into the output folder; only the small dict travels back to the client.

    results = run_tasks("scenarios.dataset:run_one", [(key, payload), ...], workers=2,
                        scheduler=None, timeout_s=600, retries=1, progress=True, desc="dataset")
    results[key] -> TaskResult(key, ok, value, error, attempts, wall_s)

Local pool (``scheduler=None``): ``workers`` long-lived ``spawn`` processes, each holding its own
pybullet client / numba code across tasks (so the JIT and pipeline caches are paid once per worker).
The parent sends one task at a time to each worker over a pipe and waits on the pipes *and the
process sentinels* with a deadline, so it knows exactly which task a worker held when it
- raised: the traceback's last line is the error;
- died (segfault, SIGKILL, os._exit): "worker died (exit code ...)"; a new worker replaces it;
- hung past ``timeout_s``: the worker is killed and replaced, "timed out after ... s".
A failed task is retried ``retries`` times (default once), then reported as failed; other tasks
are not affected. Workers ignore SIGINT; on Ctrl-C the parent kills them and re-raises
KeyboardInterrupt (the folders they were writing are temp folders, cleaned on the next run).
``workers=0`` runs in-process (debugging; no crash isolation).

Dask (``scheduler="tcp://host:8786"``, a ``distributed.Client`` or a ``LocalCluster``): the same
tasks are submitted with ``client.submit(_dask_call, fn, payload, pure=False)``; an exception is
retried ``retries`` times by resubmission; a worker that dies is handled by the Dask scheduler
(it reschedules the task, and after ``distributed.scheduler.allowed-failures`` deaths raises
KilledWorker, which is recorded as the task's error). ``timeout_s`` is NOT enforced on Dask (a
thread in a Dask worker cannot be killed): bound hung tasks with the cluster's own limits (e.g.
dask-jobqueue walltime). dask-jobqueue users create their SLURMCluster/PBSCluster and pass it (or
its ``scheduler_address``) as ``scheduler``. Workers must see the output folder (shared filesystem).
Start Dask workers with one thread each (``dask worker ADDRESS --nworkers K --nthreads 1``, or
``LocalCluster(threads_per_worker=1)``): a pybullet run is CPU-bound Python, so threads of one worker
process only share one core.
"""
from __future__ import annotations

import importlib
import multiprocessing as mp
import os
import signal
import sys
import time
import traceback
from collections import deque
from dataclasses import dataclass, field
from multiprocessing.connection import wait as mp_wait
from typing import Any, Callable, Iterable


@dataclass(frozen=True)
class TaskResult:
    key: str
    ok: bool
    value: Any = None
    error: str = ""
    attempts: int = 1
    wall_s: float = 0.0
    errors: tuple = field(default_factory=tuple)   # every failed attempt's error, in order


_FN_CACHE: dict[str, Callable] = {}


def resolve(fn_name: str) -> Callable:
    fn = _FN_CACHE.get(fn_name)
    if fn is None:
        mod, _, name = fn_name.partition(":")
        if not name:
            raise ValueError(f"task function must be 'module:function', got {fn_name!r}")
        fn = getattr(importlib.import_module(mod), name)
        _FN_CACHE[fn_name] = fn
    return fn


def _error_text(e: BaseException) -> str:
    tb = traceback.extract_tb(e.__traceback__)
    where = f" ({os.path.basename(tb[-1].filename)}:{tb[-1].lineno})" if tb else ""
    return f"{type(e).__name__}: {' '.join(str(e).split())[:400]}{where}"


def call(fn_name: str, payload) -> tuple[bool, Any, float]:
    """Run one task in this process: (ok, value or error text, wall seconds)."""
    t0 = time.perf_counter()
    try:
        val = resolve(fn_name)(payload)
        return True, val, time.perf_counter() - t0
    except Exception as e:  # noqa: BLE001 - any task error is recorded, not raised
        return False, _error_text(e), time.perf_counter() - t0


# ----------------------------------------------------------------------------- local pool
def _worker_main(conn, env: dict) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.environ.update(env)
    try:   # worker chatter (e.g. pybullet's banner from C) goes to stderr: the client's stdout stays clean
        sys.stdout.flush()
        os.dup2(2, 1)
    except OSError:
        pass
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        fn_name, payload = msg
        conn.send(call(fn_name, payload))


# one worker = one core: numerical libraries in a worker must not start their own thread pools
# (OpenBLAS would otherwise run K workers x N threads on N cores). Set in the environment the child
# is spawned with (before it imports numpy); a value the user set explicitly is kept.
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS",
               "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")


class _Slot:
    def __init__(self, ctx, env):
        self.conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(target=_worker_main, args=(child, env), daemon=True)
        saved = {k: os.environ.get(k) for k in THREAD_VARS}
        for k in THREAD_VARS:
            os.environ.setdefault(k, "1")
        try:
            self.proc.start()
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
        child.close()
        self.task = None        # (key, payload)
        self.started = 0.0

    def kill(self):
        try:
            self.proc.kill()
        except Exception:  # noqa: BLE001
            pass
        self.proc.join(5)
        self.conn.close()

    def stop(self):
        try:
            self.conn.send(None)
        except (OSError, BrokenPipeError):
            pass
        self.proc.join(2)
        if self.proc.is_alive():
            self.kill()
        else:
            self.conn.close()


class _Book:
    """Attempts, retries and results shared by both backends."""

    def __init__(self, items, retries, on_result, bar, on_retry=None):
        self.items = list(items)
        self.pending = deque(self.items)
        self.attempts: dict[str, int] = {}
        self.errors: dict[str, list] = {}
        self.results: dict[str, TaskResult] = {}
        self.retries = retries
        self.on_result = on_result
        self.on_retry = on_retry
        self.bar = bar

    def start(self, key):
        self.attempts[key] = self.attempts.get(key, 0) + 1
        return self.attempts[key]

    def done(self, key, payload, ok, value, wall):
        if not ok:
            self.errors.setdefault(key, []).append(value)
            if self.attempts[key] <= self.retries:
                self.pending.appendleft((key, payload))
                if self.bar is not None:
                    self.bar.write(f"retrying {key} after: {value}")
                if self.on_retry is not None:
                    self.on_retry(key, self.attempts[key], value)
                return
        r = TaskResult(key, ok, value if ok else None, "" if ok else value, self.attempts[key], wall,
                       tuple(self.errors.get(key, ())))
        self.results[key] = r
        if self.bar is not None:
            self.bar.update(1)
            nf = sum(1 for x in self.results.values() if not x.ok)
            if nf:
                self.bar.set_postfix_str(f"{nf} failed", refresh=False)
        if self.on_result is not None:
            self.on_result(r)


def _run_local(fn_name, book: _Book, workers: int, timeout_s: float | None, env: dict):
    if workers <= 0:
        while book.pending:
            key, payload = book.pending.popleft()
            book.start(key)
            ok, val, wall = call(fn_name, payload)
            book.done(key, payload, ok, val, wall)
        return
    ctx = mp.get_context("spawn")
    n = min(workers, len(book.pending))
    slots = [_Slot(ctx, env) for _ in range(n)]
    try:
        while book.pending or any(s.task is not None for s in slots):
            for i, s in enumerate(slots):
                if s.task is None and book.pending:
                    key, payload = book.pending.popleft()
                    book.start(key)
                    s.task, s.started = (key, payload), time.monotonic()
                    try:
                        s.conn.send((fn_name, payload))
                    except (OSError, BrokenPipeError):
                        pass  # the sentinel below reports the dead worker
            busy = [s for s in slots if s.task is not None]
            if not busy:
                continue
            now = time.monotonic()
            wait_s = None
            if timeout_s:
                wait_s = max(0.0, min(s.started + timeout_s - now for s in busy))
            ready = set(mp_wait([s.conn for s in busy] + [s.proc.sentinel for s in busy],
                                timeout=None if wait_s is None else wait_s + 0.01))
            for i, s in enumerate(slots):
                if s.task is None:
                    continue
                key, payload = s.task
                msg = None
                if s.conn in ready or s.proc.sentinel in ready:
                    try:
                        if s.conn.poll():
                            msg = s.conn.recv()
                    except (EOFError, OSError):
                        msg = None
                    if msg is not None:
                        s.task = None
                        book.done(key, payload, *msg)
                        continue
                    if not s.proc.is_alive() or s.proc.sentinel in ready:
                        s.proc.join(1)
                        code = s.proc.exitcode
                        desc = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
                        s.kill()
                        slots[i] = _Slot(ctx, env)
                        book.done(key, payload, False, f"worker died ({desc}) while running {key}",
                                  time.monotonic() - s.started)
                        continue
                if timeout_s and time.monotonic() - s.started > timeout_s:
                    s.kill()
                    slots[i] = _Slot(ctx, env)
                    book.done(key, payload, False, f"timed out after {timeout_s:g} s (worker killed)",
                              time.monotonic() - s.started)
    except BaseException:
        for s in slots:
            s.kill()
        raise
    for s in slots:
        s.stop()


# ----------------------------------------------------------------------------- dask
SCHEDULER_CONNECT_TIMEOUT_S = 10.0     # --scheduler: a scheduler that does not answer within this is an error


def run_with_scheduler(address, fn):
    """fn(scheduler): the Dask client of ``address`` (connected and checked up front), or None for
    the local pool; the client is closed afterwards."""
    scheduler = connect_scheduler(address) if address is not None else None
    try:
        return fn(scheduler)
    finally:
        if scheduler is not None:
            scheduler.close()


def connect_scheduler(address, timeout_s: float | None = None):
    """A ``distributed.Client`` for a scheduler address given on the command line, checked before any
    work starts: a malformed address or a scheduler that does not answer within ``timeout_s``
    (default ``SCHEDULER_CONNECT_TIMEOUT_S``, env ``PIGTWIN_SCHEDULER_TIMEOUT_S``) is an InputError
    naming ``--scheduler``. The caller closes the client."""
    import re

    from navcore.errors import InputError

    s = str(address).strip()
    m = re.fullmatch(r"(?:(tcp|tls|ws|wss|ucx|inproc)://)?(\[[0-9a-fA-F:]+\]|[A-Za-z0-9._-]+):([0-9]{1,5})", s)
    if not m or not 0 < int(m.group(3)) < 65536:
        raise InputError(f"not a Dask scheduler address (expected tcp://HOST:PORT), got {s!r}", field="--scheduler")
    if m.group(1) is None:
        s = f"tcp://{s}"
    if timeout_s is None:
        try:
            timeout_s = float(os.environ.get("PIGTWIN_SCHEDULER_TIMEOUT_S", SCHEDULER_CONNECT_TIMEOUT_S))
        except ValueError:
            timeout_s = SCHEDULER_CONNECT_TIMEOUT_S
    try:
        from distributed import Client
    except ImportError:
        raise InputError("--scheduler needs the 'distributed' package (pip install 'dask[distributed]')",
                         field="--scheduler") from None
    try:
        return Client(s, timeout=timeout_s)
    except Exception as e:  # noqa: BLE001 - OSError, TimeoutError, ValueError from the comm layer
        raise InputError(f"cannot connect to the Dask scheduler {s} within {timeout_s:g} s "
                         f"({type(e).__name__}: {' '.join(str(e).split())[:160]})", field="--scheduler") from None


def _dask_call(fn_name, payload):
    return call(fn_name, payload)


def _client(scheduler):
    from distributed import Client

    if isinstance(scheduler, Client):
        return scheduler, False
    if hasattr(scheduler, "scheduler_address"):      # LocalCluster / SLURMCluster / ...
        return Client(scheduler), True
    return Client(str(scheduler)), True


def _run_dask(fn_name, book: _Book, scheduler, timeout_s):
    from distributed import as_completed

    client, own = _client(scheduler)
    try:
        futs = {}
        token = os.urandom(4).hex()   # keys unique per study: a long-lived scheduler may remember old ones

        def submit(key, payload):
            n = book.start(key)
            f = client.submit(_dask_call, fn_name, payload, pure=False, key=f"pigtwin-{token}-{key}-a{n}")
            futs[f] = (key, payload, time.monotonic())
            return f

        ac = as_completed([submit(*book.pending.popleft()) for _ in range(len(book.pending))])
        for f in ac:
            key, payload, t0 = futs.pop(f)
            try:
                ok, val, wall = f.result()
            except Exception as e:  # noqa: BLE001 - KilledWorker, CancelledError, ...
                ok, val, wall = False, _error_text(e), time.monotonic() - t0
            book.done(key, payload, ok, val, wall)
            while book.pending:
                ac.add(submit(*book.pending.popleft()))
    finally:
        if own:
            client.close()


# ----------------------------------------------------------------------------- entry point
def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def run_tasks(fn_name: str, items: Iterable[tuple[str, Any]], *, workers: int | None = None, scheduler=None,
              timeout_s: float | None = None, retries: int = 1, progress: bool = False, desc: str = "tasks",
              on_result: Callable[[TaskResult], None] | None = None, env: dict | None = None,
              on_retry: Callable[[str, int, str], None] | None = None) -> dict[str, TaskResult]:
    """Run every task once (plus retries); returns {key: TaskResult} in the order of ``items``.
    ``on_result(TaskResult)`` is called as each task finishes (for good), ``on_retry(key, attempt,
    error)`` as soon as an attempt fails and the task is queued again."""
    items = list(items)
    keys = [k for k, _ in items]
    if len(set(keys)) != len(keys):
        raise ValueError("task keys must be unique")
    bar = None
    if progress and items:
        from tqdm import tqdm

        bar = tqdm(total=len(items), desc=desc, unit="run", file=sys.stderr, dynamic_ncols=True)
    book = _Book(items, retries, on_result, bar, on_retry)
    try:
        if scheduler is not None:
            _run_dask(fn_name, book, scheduler, timeout_s)
        else:
            _run_local(fn_name, book, default_workers() if workers is None else int(workers), timeout_s,
                       dict(env or {}))
    finally:
        if bar is not None:
            bar.close()
    return {k: book.results[k] for k in keys if k in book.results}


# ----------------------------------------------------------------------------- fault injection
def probe_task(p: dict) -> dict:
    """A task for tests and drills: ``{'value': x, 'fail': 'raise'|'exit'|'kill'|'hang'|None,
    'once_marker': path}``. With ``once_marker`` the failure happens only on the first attempt (the
    marker file is created then), so a retry succeeds."""
    mode = p.get("fail")
    marker = p.get("once_marker")
    if mode and marker:
        if os.path.exists(marker):
            mode = None
        else:
            with open(marker, "w") as fh:
                fh.write(str(os.getpid()))
    if p.get("sleep_s"):
        time.sleep(float(p["sleep_s"]))
    if mode == "raise":
        raise RuntimeError(f"injected failure for value {p.get('value')}")
    if mode == "exit":
        os._exit(3)
    if mode == "kill":
        os.kill(os.getpid(), signal.SIGKILL)
    if mode == "hang":
        time.sleep(3600)
    v = p.get("value", 0)
    return {"value": v, "square": v * v, "pid": os.getpid()}
