"""The same work on a running Dask cluster (``skinrender batch --scheduler tcp://HOST:PORT``).

Each group of work items becomes one task. Paths in the items are absolute already (the manifest
resolves them), so any worker that sees the same file system can run any task. A Dask task is a
plain function call in a long-lived worker process, so the GL context and the last model have to
live in that process between calls: :func:`_thread_session` keeps one WorkerSession per worker
thread (a GL context is current on one thread only). It is the one per-process cache in
skinrender; the contexts are released when the worker process exits.

Connecting is bounded by Dask's own connect timeout (``distributed.comm.timeouts.connect``, e.g.
``DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT=10s``): distributed itself waits for a scheduler's
first message without one, and takes any 8 bytes for the length of that message (a web server's
``HTTP/1.1`` asks for exabytes), so a ``tcp://`` address is first checked with a plain socket that
reads at most the 8 bytes of that length, and the client is then created on a thread that is given up on
when the time is over.

Job timeouts: a task tells the batch (by a Dask event) when it starts each item and what each
item did. A running Dask task cannot be stopped from outside, so an item past its time is
reported as timed out and its task cancelled, the later items of its group fail with it (they
would run on the stuck thread), and the stuck thread stays busy until the item returns (restart
that worker to free it); the task then runs nothing more.
"""

from __future__ import annotations

import functools
import queue
import socket
import struct
import threading
import time
import uuid
from collections import deque
from collections.abc import Hashable
from dataclasses import asdict
from typing import TYPE_CHECKING, Any

from skinrender.batch.session import WorkerSession
from skinrender.batch.work import FramesDone, TaskResult, WorkItem, time_allowed
from skinrender.errors import OptionError

if TYPE_CHECKING:
    from distributed import Client

POLL_SECONDS = 0.5  # the longest the batch waits for news before it looks for items past their time
RETRY_SECONDS = 0.25  # between attempts while a starting scheduler still refuses connections
MAX_FIRST_MESSAGE = 1 << 20  # a scheduler's handshake is a few hundred bytes
SLACK_SECONDS = 1.0  # on top of the connect timeout, for the client's own steps after connecting


@functools.lru_cache(maxsize=1)
def _thread_sessions() -> threading.local:
    """Created on the first task a worker process runs, then kept for the process's lifetime."""
    return threading.local()


def _thread_session() -> WorkerSession:
    sessions = _thread_sessions()
    if not hasattr(sessions, "session"):
        sessions.session = WorkerSession()
    return sessions.session


def run_group(group: list[WorkItem], topic: str | None = None, job_timeout: float | None = None) -> list[TaskResult]:
    """The Dask task: run a group's items in order in this worker thread's session.

    With ``topic``, log each item's start and result under it (for the batch's job timeout), and
    stop after an item that ran past its time: the batch has failed the rest of the group already.
    """
    session = _thread_session()
    log = _event_log(topic)
    results = []
    for item in group:
        log({"start": item.key})
        started = time.monotonic()
        results.append(session.execute(item))
        log({"result": asdict(results[-1])})
        if time.monotonic() - started > time_allowed(item, job_timeout):
            break
    return results


def _event_log(topic: str | None):
    if topic is None:
        return lambda message: None
    from distributed import get_worker

    worker = get_worker()
    return lambda message: worker.log_event(topic, message)


def connect_timeout() -> float:
    """Dask's connect timeout, in seconds (``distributed.comm.timeouts.connect``)."""
    import dask
    from dask.utils import parse_timedelta

    return float(parse_timedelta(dask.config.get("distributed.comm.timeouts.connect"), default="seconds"))


def connect(address: str) -> Client:
    """A client of the scheduler at ``address``, or OptionError within :func:`connect_timeout`.

    Raises
    ------
    OptionError
        ``cannot connect to the Dask scheduler at ADDRESS within N s: REASON``.
    """
    from distributed import Client
    from distributed.comm.addressing import parse_address

    timeout = connect_timeout()
    deadline = time.monotonic() + timeout

    def failed(reason: str) -> OptionError:
        return OptionError(f"cannot connect to the Dask scheduler at {address} within {timeout:g} s: {reason}")

    try:
        scheme, location = parse_address(address)
        reason = _check_tcp(location, deadline) if scheme == "tcp" else None
    except ValueError as exc:
        raise failed(str(exc)) from None
    if reason is not None:
        raise failed(reason)
    outcome: dict[str, Any] = {}

    def create() -> None:
        try:
            outcome["client"] = Client(address, set_as_default=False, timeout=max(0.1, deadline - time.monotonic()))
        except Exception as exc:
            outcome["error"] = exc

    thread = threading.Thread(target=create, name="skinrender-dask-connect", daemon=True)
    thread.start()
    thread.join(max(0.0, deadline - time.monotonic()) + SLACK_SECONDS)
    if "client" in outcome:
        return outcome["client"]
    if "error" in outcome:
        raise failed(f"{type(outcome['error']).__name__}: {outcome['error']}")
    raise failed("it accepted the connection but did not complete Dask's handshake")


def _check_tcp(location: str, deadline: float) -> str | None:
    """Why ``HOST:PORT`` is not a Dask scheduler, from the 8-byte length that opens what a scheduler
    sends first; None when it looks like one."""
    from distributed.comm.addressing import parse_host_port

    host, port = parse_host_port(location, 8786)
    while True:
        try:
            sock = socket.create_connection((host, port), timeout=max(0.01, deadline - time.monotonic()))
            break
        except ConnectionRefusedError:
            if time.monotonic() + RETRY_SECONDS >= deadline:  # a scheduler just starting may refuse for a while
                return "connection refused (is the scheduler running?)"
            time.sleep(RETRY_SECONDS)
        except TimeoutError:
            return "no answer"
        except OSError as exc:
            return exc.strerror or str(exc)
    with sock:
        header = b""
        while len(header) < 8:
            sock.settimeout(max(0.01, deadline - time.monotonic()))
            try:
                data = sock.recv(8 - len(header))
            except TimeoutError:
                return "it accepted the connection but sent nothing (is it a Dask scheduler?)"
            except OSError as exc:
                return exc.strerror or str(exc)
            if not data:
                return "it closed the connection without a Dask handshake"
            header += data
    (length,) = struct.unpack("Q", header)  # distributed's framing: native unsigned 64-bit
    if not 0 < length <= MAX_FIRST_MESSAGE:
        shown = header.decode("ascii", "replace")
        return (
            f"it answered {shown!r}..., not as a Dask scheduler does (a web server? give the scheduler's "
            "own address, tcp://HOST:8786 by default, not its dashboard's)"
        )
    return None


class DaskExecutor:
    """Submits groups to the cluster at ``address``; progress arrives per finished item.

    ``job_timeout`` is ``--job-timeout`` (None: :func:`~skinrender.batch.work.time_allowed`'s
    default); see the module docstring for what a timeout can do on a cluster.
    """

    def __init__(self, address: str, job_timeout: float | None = None) -> None:
        self._client = connect(address)
        self.job_timeout = job_timeout
        self.workers = max(1, sum(self._client.nthreads().values()))
        self._topic = f"skinrender-batch-{uuid.uuid4().hex}"
        # What the tasks log and the futures that finish, put here by the client's threads, in order.
        self._inbox: queue.SimpleQueue = queue.SimpleQueue()
        self._client.subscribe_topic(self._topic, lambda event: self._inbox.put(("event", event[1])))
        self._groups: dict[Hashable, tuple[Any, list[WorkItem]]] = {}  # task key -> future, its items
        self._task_of: dict[int, Hashable] = {}  # item key -> task key
        self._logged: dict[Hashable, list[TaskResult]] = {}  # task key -> results its task reported so far
        self._running: dict[Hashable, tuple[int, float, float]] = {}  # task key -> item key, deadline, seconds allowed
        self._ready: deque = deque()

    def __enter__(self) -> DaskExecutor:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(wait=exc_type is None)

    def submit(self, group: list[WorkItem]) -> None:
        future = self._client.submit(run_group, group, self._topic, self.job_timeout, pure=False)
        self._groups[future.key] = (future, group)
        self._logged[future.key] = []
        self._task_of.update((item.key, future.key) for item in group)
        future.add_done_callback(lambda done: self._inbox.put(("done", done)))

    def next_event(self) -> FramesDone | TaskResult:
        while not self._ready:
            self._stop_overdue()
            if self._ready:
                break
            deadline = min((running[1] for running in self._running.values()), default=float("inf"))
            try:
                kind, payload = self._inbox.get(timeout=max(0.0, min(POLL_SECONDS, deadline - time.monotonic())))
            except queue.Empty:
                continue
            if kind == "done":
                self._finished(payload)
            else:
                self._logged_event(payload)
        return self._ready.popleft()

    def _logged_event(self, message: dict) -> None:
        if "start" in message:
            key = message["start"]
            task = self._task_of.get(key)
            if task in self._groups:
                item = next(item for item in self._groups[task][1] if item.key == key)
                seconds = time_allowed(item, self.job_timeout)
                self._running[task] = (key, time.monotonic() + seconds, seconds)
        elif (task := self._task_of.get(message["result"]["key"])) in self._logged:
            fields = message["result"]
            self._logged[task].append(TaskResult(**{**fields, "warnings": tuple(fields["warnings"])}))
            if self._running.get(task, (None,))[0] == fields["key"]:
                del self._running[task]

    def _finished(self, future) -> None:
        if future.key not in self._groups:
            return  # timed out and cancelled already
        _, group = self._groups.pop(future.key)
        self._running.pop(future.key, None)
        del self._logged[future.key]
        try:
            results = future.result()
        except Exception as exc:  # the task never ran to the end: a worker died or was lost
            reason = f"the Dask task failed: {type(exc).__name__}: {exc}"
            self._ready.extend(TaskResult(item.key, error=reason, failure="crash") for item in group)
            return
        self._ready.extend(results)
        self._ready.extend(_not_run(group[len(results) :]))  # it stopped after an item past its time

    def _stop_overdue(self) -> None:
        now = time.monotonic()
        for task, (key, deadline, seconds) in list(self._running.items()):
            if now < deadline:
                continue
            future, group = self._groups.pop(task)
            del self._running[task]
            self._client.cancel([future])
            finished = self._logged.pop(task)
            self._ready.extend(finished)
            self._ready.append(
                TaskResult(
                    key,
                    seconds=seconds,
                    error=f"timed out after {seconds:g} s on the Dask cluster; a running Dask task cannot be "
                    "stopped, so its worker thread stays busy until the job returns (restart that worker to free it)",
                    failure="timeout",
                )
            )
            later = [item for item in group if item.key != key and item.key not in {r.key for r in finished}]
            self._ready.extend(_not_run(later))

    def close(self, wait: bool = True) -> None:
        if not wait:
            self._client.cancel([future for future, _ in self._groups.values()])
        self._client.unsubscribe_topic(self._topic)
        self._client.close()


def _not_run(items: list[WorkItem]) -> list[TaskResult]:
    """The items of a Dask task left behind one that ran past its time (they would run on its thread)."""
    reason = "not run: it came after a job that timed out in the same Dask task"
    return [TaskResult(item.key, error=reason, failure="timeout") for item in items]
