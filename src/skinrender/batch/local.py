"""Local worker processes: each holds one GL context for its lifetime and takes whole groups.

A worker is forked where that is safe (:func:`start_method`): it then starts in milliseconds with
every module the parent imported, where a spawned one pays a fresh interpreter and its imports
(0.3 - 0.5 s on the 2-core machine of benchmarks/RESULTS.md). A process that has loaded a GL
driver is never forked: a context, and the driver threads behind it, do not survive ``fork``.
The parent puts groups of work items on one queue; a worker takes a
group, runs its items in order in one WorkerSession (so the group's model is loaded once) and
reports frame progress and results on an event queue. A worker that dies (a driver crash) fails
only the items it held, and is replaced.

A worker says when it starts each item; one that is still on it when the item's time is up (see
:func:`~skinrender.batch.work.time_allowed`: a hung GL call, an encoder that never returns) is
stopped, with the processes it started, and replaced: the item fails as timed out and the items
of its group it had not started go back on the queue. The stopped worker's temporaries and locks
are then nobody's (:func:`skinrender.atomic.remove_stale_temporaries`).
"""

from __future__ import annotations

import importlib
import multiprocessing
import queue
import signal
import sys
import threading
import time
import warnings
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING

from skinrender.batch.processes import descendants, kill
from skinrender.batch.session import WorkerSession
from skinrender.batch.work import FramesDone, TaskResult, WorkItem, time_allowed
from skinrender.terminal import leave

if TYPE_CHECKING:
    from multiprocessing.context import ForkContext, SpawnContext

POLL_SECONDS = 0.5  # how often a silent parent checks that its workers are alive
STOP_SECONDS = 10.0
STUCK_GRACE_SECONDS = 2.0  # a stuck worker's time to unwind after SIGTERM, then for its encoder's end
STOP_SIGNALS = tuple(sig for sig in (signal.SIGTERM, getattr(signal, "SIGHUP", None)) if sig is not None)
GL_LIBRARIES = ("libEGL", "libGL", "libOSMesa")  # file name prefixes; DRI drivers end in _dri.so
# What every job imports, whatever it renders: a worker imports them while the batch plans
# (numpy.ma: np.unique imports it on first use).
WARM_MODULES = (
    "skinrender.pipeline",
    "skinrender.renderer.renderer",
    "skinrender.output.sequence",
    "skinrender.output.png",
    "numpy.ma",
)


def start_method() -> str:
    """How an executor made now starts its workers: "fork" on Linux while this process runs no
    other Python thread and has loaded no GL driver, else "spawn"."""
    if sys.platform != "linux" or threading.active_count() > 1 or gl_driver_loaded():
        return "spawn"
    return "fork"


def gl_driver_loaded() -> bool:
    """Whether a GL library (EGL, GL, OSMesa, a DRI driver) is mapped into this process: a context
    was made here, by skinrender or by the program that called it."""
    try:
        with open("/proc/self/maps") as maps:
            names = {line.rpartition("/")[2] for line in maps}
    except OSError:
        return True  # cannot tell: assume the worst
    return any(name.startswith(GL_LIBRARIES) or "_dri.so" in name for name in names)


def _worker_main(worker: int, todo, events) -> None:
    """The loop of one worker process; a None group tells it to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides how to stop on Ctrl-C
    # The parent stops a busy worker with SIGTERM: unwind (not die) so that its writer removes its
    # temporary file or finishes the video it holds, and the GL context is released. A closed
    # terminal (SIGHUP, whose handler a forked worker would otherwise take from the CLI) alike.
    for stop in STOP_SIGNALS:
        signal.signal(stop, _exit_cleanly)
    try:
        _warm_up()
        with WorkerSession() as session:
            session.open_device()
            while (group := todo.get()) is not None:
                events.put(("take", worker, [item.key for item in group]))
                for item in group:
                    events.put(("start", worker, item.key))

                    def progress(done: int, total: int, key: int = item.key) -> None:
                        events.put(("frames", worker, FramesDone(key, done)))

                    events.put(("result", worker, session.execute(item, progress)))
    except SystemExit as stopped:
        # Stopped by the parent, its writers and context unwound: leave now, without flushing the
        # events queue to a parent that no longer reads it, nor joining the queue's thread, whose
        # lock the signal may have interrupted (at exit, multiprocessing would wait on it forever).
        events.cancel_join_thread()
        leave(stopped.code if isinstance(stopped.code, int) else 1)
    # Told to stop, with its work reported and its context released: leave at once. The
    # interpreter's teardown (every module, the driver's libraries) takes a worker 0.05 - 0.1 s,
    # which the batch waits for before it reports.
    events.close()
    events.join_thread()
    leave(0)


def _warm_up() -> None:
    """What the first job needs whatever it is: WARM_MODULES, the image plugins Pillow opens
    textures with, and the studio light. The first worker starts before the parent has planned
    the manifest, so this overlaps with that."""
    from PIL import Image

    from skinrender.renderer.studio_light import packaged

    for module in WARM_MODULES:
        importlib.import_module(module)
    Image.preinit()
    packaged()


def _exit_cleanly(signum: int, frame: object) -> None:
    # One stop is enough: a second signal (SIGHUP to the terminal's group, then the parent's SIGTERM)
    # must not cut the unwinding short and leave a temporary behind.
    for stop in STOP_SIGNALS:
        signal.signal(stop, signal.SIG_IGN)
    raise SystemExit(128 + signum)


class LocalExecutor:
    """Runs groups of work items on ``workers`` local processes (see the module docstring).

    ``job_timeout`` is ``--job-timeout`` (None: :func:`~skinrender.batch.work.time_allowed`'s default).
    """

    def __init__(self, workers: int, job_timeout: float | None = None) -> None:
        self.job_timeout = job_timeout
        # One start method for all its workers, replacements too: a queue made for forked workers
        # cannot be handed to a spawned one. multiprocessing resets its queues' threads in a fork.
        self.start_method = start_method()
        self._mp: ForkContext | SpawnContext = (
            multiprocessing.get_context("fork") if self.start_method == "fork" else multiprocessing.get_context("spawn")
        )
        self._todo = self._mp.Queue()
        self._events = self._mp.Queue()
        self._processes: dict[int, multiprocessing.process.BaseProcess] = {}
        self._held: dict[int, set[int]] = {}
        self._items: dict[int, WorkItem] = {}  # key -> the latest attempt submitted
        self._running: dict[int, tuple[int, float, float]] = {}  # worker -> key, deadline, seconds allowed
        self._ready: deque = deque()
        self._early: deque = deque()  # events read while a stuck worker was being stopped
        self._next_id = 0
        self.workers = 0
        self.add_workers(workers)

    def __enter__(self) -> LocalExecutor:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(wait=exc_type is None)

    def add_workers(self, count: int) -> None:
        """Start ``count`` more workers (the batch starts one before it plans, the rest after)."""
        for _ in range(count):
            self._start_worker()
        self.workers += max(count, 0)

    def submit(self, group: list[WorkItem]) -> None:
        self._items.update((item.key, item) for item in group)
        self._todo.put(group)

    def next_event(self) -> FramesDone | TaskResult:
        """The next progress report or result, waiting as long as the workers work."""
        while not self._ready:
            deadline = min((running[1] for running in self._running.values()), default=float("inf"))
            wait = max(0.0, min(POLL_SECONDS, deadline - time.monotonic()))
            try:
                kind, worker, payload = self._early.popleft() if self._early else self._events.get(timeout=wait)
            except queue.Empty:
                self._replace_dead_workers()
                self._stop_stuck_workers()
                continue
            if worker not in self._processes:
                continue  # from a worker stopped or lost: its items are accounted for already
            if kind == "take":
                self._held[worker] = set(payload)
            elif kind == "start":
                seconds = time_allowed(self._items[payload], self.job_timeout)
                self._running[worker] = (payload, time.monotonic() + seconds, seconds)
            else:
                if kind == "result":
                    self._held.get(worker, set()).discard(payload.key)
                    self._running.pop(worker, None)
                self._ready.append(payload)
            self._stop_stuck_workers()  # also while other workers keep reporting
        return self._ready.popleft()

    def close(self, wait: bool = True) -> None:
        """Stop the workers: let them finish (``wait``) or terminate them at once, in bounded time
        either way (a worker stuck in a driver call or on a hung encoder is killed)."""
        if wait:
            for _ in self._processes:
                self._todo.put(None)
            for process in self._processes.values():
                process.join(STOP_SECONDS)
        stop_workers([process for process in self._processes.values() if process.is_alive()], grace=STOP_SECONDS)
        self._processes.clear()
        for q in (self._todo, self._events):
            q.close()
            q.join_thread()

    def _start_worker(self) -> None:
        worker, self._next_id = self._next_id, self._next_id + 1
        process = self._mp.Process(
            target=_worker_main, args=(worker, self._todo, self._events), name=f"skinrender-batch-{worker}", daemon=True
        )
        with warnings.catch_warnings():
            # Python 3.12+ warns of any fork in a process with threads. Ours are numpy's idle BLAS
            # pool, which stops itself across a fork, and the queues' feeders, which multiprocessing
            # resets in the child; a caller's own thread makes start_method spawn.
            warnings.filterwarnings("ignore", r".*multi-threaded, use of fork\(\)", DeprecationWarning)
            process.start()
        self._processes[worker] = process

    def _replace_dead_workers(self) -> None:
        for worker, process in list(self._processes.items()):
            if process.is_alive():
                continue
            process.join()
            del self._processes[worker]
            self._running.pop(worker, None)
            reason = f"the worker process (pid {process.pid}) {exit_description(process.exitcode)} while rendering this"
            self._ready.extend(
                TaskResult(key, error=reason, failure="crash") for key in sorted(self._held.pop(worker, ()))
            )
            self._start_worker()

    def _stop_stuck_workers(self) -> None:
        now = time.monotonic()
        for worker, (key, deadline, seconds) in list(self._running.items()):
            if now < deadline:
                continue
            stop_workers([self._processes.pop(worker)], join=self._join)
            del self._running[worker]
            waiting = sorted(self._held.pop(worker, set()) - {key})
            self._ready.append(
                TaskResult(
                    key,
                    seconds=seconds,
                    error=f"timed out after {seconds:g} s, so its worker process was stopped "
                    "(if the job needs longer, raise --job-timeout or split it with --chunk)",
                    failure="timeout",
                )
            )
            if waiting:  # never started: not theirs to fail
                self._todo.put([self._items[k] for k in waiting])
            self._start_worker()

    def _join(self, process: multiprocessing.process.BaseProcess, seconds: float) -> None:
        """Wait up to ``seconds`` for ``process`` to end, reading the events queue meanwhile: an
        exiting worker first sends what it has queued, and could not while the queue is full."""
        deadline = time.monotonic() + seconds
        while process.is_alive() and (left := deadline - time.monotonic()) > 0:
            try:
                self._early.append(self._events.get(timeout=min(0.05, left)))
            except queue.Empty:
                pass


def stop_workers(
    processes: list[multiprocessing.process.BaseProcess],
    grace: float = STUCK_GRACE_SECONDS,
    join: Callable[[multiprocessing.process.BaseProcess, float], None] | None = None,
) -> None:
    """Stop worker processes and whatever they started, in bounded time (about 2 x ``grace``);
    ``join(process, seconds)`` waits for one to end (default: ``process.join(seconds)``).

    SIGTERM first, so that each unwinds like an interrupted render (its writers finish or remove
    what they hold); one still waiting for its encoder after ``grace`` gets unstuck when the
    encoder is killed, and one stuck inside a driver call, where no signal handler runs, is
    killed after ``grace`` more.
    """
    join = join or (lambda process, seconds: process.join(seconds))

    def wait_all() -> None:
        deadline = time.monotonic() + grace
        for process in processes:
            join(process, max(0.0, deadline - time.monotonic()))

    helpers = [helper for process in processes if process.pid is not None for helper in descendants(process.pid)]
    for process in processes:
        process.terminate()
    wait_all()
    if stuck := [process for process in processes if process.is_alive() and process.pid is not None]:
        helpers += [helper for process in stuck if process.pid is not None for helper in descendants(process.pid)]
        kill(helpers)
        wait_all()
    for process in processes:
        if process.is_alive():
            process.kill()
        process.join()
    kill(helpers)  # what they could not stop themselves: orphans now, found by the lists taken before


def exit_description(code: int | None) -> str:
    """How a process ended: "was killed by signal SIGSEGV (11)" or "exited with code 3"."""
    if code is not None and code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = "an unknown signal"
        return f"was killed by signal {name} ({-code})"
    return f"exited with code {code}"
