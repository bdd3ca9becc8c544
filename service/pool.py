"""The solve pool: worker processes, each on its own socket pair, driven from the event loop.

``concurrent.futures.ProcessPoolExecutor`` hands every call through a management thread,
a feeder thread and a result queue; for a 20-point solve (~2 ms of work, ~18 KB answered)
that hand-off cost the server process about as much CPU as HTTP, validation and the
response together (bench/load.py with the solve replaced by a canned answer: the pool
alone capped the solve endpoint at a third of ``/healthz``'s rate, an in-process call at
half). Here each worker is a spawned process with one duplex ``multiprocessing.Pipe``;
the event loop writes the pickled call to it and awaits the answer on the same socket
(asyncio streams, no thread, no extra copy), framed as ``Connection.send_bytes`` frames it.

A call goes to an idle worker, or is written behind the one a worker is running (up to
``depth`` = 2 per worker): the worker finds it waiting instead of idling while the loop
answers the last call and hands over the next (the 20-point load: +13-20% solves/s).

What the executor did that matters is kept, and some things are better:

- a worker that dies (killed, out of memory) costs only the call it was running: that call
  raises :class:`WorkerDied` (the service answers 503 ``worker-lost``), the calls written
  behind it, which had not started, run on another worker, the process's exit is seen at
  once (its sentinel is watched by the loop, idle or busy) and a replacement is started and
  warmed in the background;
- a call that outlives its timeout while running has its worker killed and replaced, so
  runaway work does not keep holding a core (the executor could only stop waiting for it);
- a call whose awaiting task is cancelled (a client that went away) or times out while it
  still waits in the pool's queue is dropped; one already written to a worker runs there,
  its answer discarded, and the worker serves on.

The price of writing calls ahead: a call written behind a long one would wait for it even
if another worker fell idle meanwhile. So a caller says whether its call is ``brief`` (the
service: curve solves of at most ``PIPELINE_POINTS`` points), and calls are written only
behind brief ones; a vectorize or a large solve runs alone on its worker.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import logging
import multiprocessing
import os
import pickle
import signal
import socket
import struct
from collections import deque
from collections.abc import Callable, Coroutine
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from typing import Any, TypeVar

from service.observability import WORKER_RESTARTS

log = logging.getLogger("kcurve")
T = TypeVar("T")

#: The first frame a worker sends once its initializer has run.
READY = b"ready"
#: Seconds a new worker may take by default to start and warm up before it counts as failed
#: (killed and started again). A warm-up that compiles every kernel (a fresh clone, or the
#: first start after a change to solver/) took 118 s for the service's two workers at once on
#: this 2-core machine (session 35), longer on a slower one; the service's own is
#: ``KCURVE_WORKER_START_TIMEOUT``.
START_TIMEOUT = 600.0
#: Curve solves of at most this many points count as brief (a 200-point closed κ-curve
#: takes ~25 ms here; bench/solver.py): calls may be written behind them.
PIPELINE_POINTS = 200
#: Read buffer of a worker's stream (answers of several MB arrive in fewer wake-ups).
STREAM_LIMIT = 4 * 1024 * 1024
#: Seconds to wait for a worker to exit after its pipe closed, before it is killed.
EXIT_GRACE = 5.0


#: Thread pools of native libraries (OpenBLAS under numpy and under scipy, OpenMP, MKL), set
#: to one thread for spawned workers unless the operator set them: a worker is one core's
#: worth of work, and those pools' spinning threads on a core another worker computes on
#: made two concurrent auto-mode vectorizes of sk_horse take 136 ms each instead of 79 (alone:
#: 80 either way), and two dense least-squares fallbacks 18 s instead of 5.
NATIVE_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def limit_native_threads() -> None:
    """One native thread per process started from here on (each reads the variables as it loads a library)."""
    for name in NATIVE_THREAD_VARS:
        os.environ.setdefault(name, "1")


class WorkerDied(Exception):
    """The worker process ended while it was running a call."""


def _serve(conn: Connection, initializer: Callable[[], None] | None) -> None:
    """A worker's life: warm up, say ready, then answer calls until the pipe closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the server process handles stopping
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if initializer is not None:
        initializer()
    # what warm-up loaded (modules, compiled kernels, the model) lives as long as the worker:
    # keep the collector's full passes from walking it after every few hundred requests
    gc.collect()
    gc.freeze()
    try:
        conn.send_bytes(READY)
    except OSError:  # the pool closed while this worker warmed up
        return
    while True:
        try:
            data = conn.recv_bytes()
        except (EOFError, OSError):
            return
        try:
            fn, args = pickle.loads(data)
            out = pickle.dumps((True, fn(*args)), protocol=pickle.HIGHEST_PROTOCOL)
        except BaseException as exc:  # noqa: BLE001 - every failure goes back to the caller
            try:
                out = pickle.dumps((False, exc), protocol=pickle.HIGHEST_PROTOCOL)
            except Exception:  # noqa: BLE001 - an exception that does not pickle
                out = pickle.dumps((False, RuntimeError(f"{type(exc).__name__}: {exc}")))
        try:
            conn.send_bytes(out)
        except OSError:  # the server closed the pipe (shutting down, or it gave up on this worker)
            return


def _frame(payload: bytes) -> bytes:
    """``payload`` framed as ``Connection.send_bytes`` frames it (its ``recv_bytes`` reads it)."""
    n = len(payload)
    head = struct.pack("!i", n) if n <= 0x7FFFFFFF else struct.pack("!i", -1) + struct.pack("!Q", n)
    return head + payload


async def _read_frame(reader: asyncio.StreamReader) -> bytes:
    """One frame written by ``Connection.send_bytes``."""
    (n,) = struct.unpack("!i", await reader.readexactly(4))
    if n == -1:
        (n,) = struct.unpack("!Q", await reader.readexactly(8))
    return await reader.readexactly(n)


@dataclass(eq=False)
class _Call:
    payload: bytes
    future: asyncio.Future[tuple[bool, Any]]
    brief: bool = False
    worker: _Worker | None = None
    #: Set once the call is written to a worker (``run(..., count_waiting=False)`` only).
    started: asyncio.Future[None] | None = None


@dataclass(eq=False)
class _Worker:
    proc: BaseProcess
    reader: asyncio.StreamReader
    writer: asyncio.StreamWriter
    #: Calls written to this worker, oldest first: the first is running, the rest wait in
    #: its pipe (it reads the next one only after answering).
    line: deque[_Call] = field(default_factory=deque)
    dead: bool = False


@dataclass(eq=False)
class WorkerPool:
    """``size`` worker processes running ``initializer`` at start, then calls from :meth:`run`.

    Create and use it from one event loop. :meth:`start` spawns the workers;
    :attr:`ready` is set once all of them have warmed up. A call goes to an idle worker if
    there is one, else it is written behind a running call (up to ``depth`` calls per
    worker), so that a worker finds its next call waiting instead of idling while the event
    loop answers the last one and hands over the next.
    """

    size: int
    initializer: Callable[[], None] | None = None
    depth: int = 2
    restarts: int = 0
    #: Seconds a worker may take to start and run ``initializer`` before it counts as failed.
    start_timeout: float = START_TIMEOUT
    ready: asyncio.Event = field(default_factory=asyncio.Event)
    _queue: deque[_Call] = field(default_factory=deque)
    _workers: set[_Worker] = field(default_factory=set)
    _tasks: set[asyncio.Task[Any]] = field(default_factory=set)
    #: Workers spawned and warming up (not yet ready), and the tasks starting them: closing
    #: kills the first and waits for the second (a cancelled start could leak its socket).
    _starting: set[_Worker] = field(default_factory=set)
    _adding: set[asyncio.Task[Any]] = field(default_factory=set)
    _closed: asyncio.Event = field(default_factory=asyncio.Event)
    _closing: bool = False

    def __post_init__(self) -> None:
        self._ctx = multiprocessing.get_context("spawn")  # no fork of a threaded server
        limit_native_threads()

    @property
    def pids(self) -> list[int]:
        """Process ids of the live workers."""
        return [w.proc.pid for w in self._workers if not w.dead and w.proc.pid is not None]

    async def start(self) -> None:
        """Spawn every worker; :attr:`ready` is set when all have said ready."""
        started = [self._background(self._add()) for _ in range(self.size)]

        async def all_ready() -> None:
            results = await asyncio.gather(*started, return_exceptions=True)
            if all(r is True for r in results):
                self.ready.set()

        self._background(all_ready())

    def _background(self, coro: Coroutine[Any, Any, Any]) -> asyncio.Task[Any]:
        task = asyncio.get_running_loop().create_task(coro)
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)
        return task

    def _spawn(self) -> tuple[BaseProcess, socket.socket]:
        parent, child = self._ctx.Pipe(duplex=True)
        proc = self._ctx.Process(
            target=_serve, args=(child, self.initializer), daemon=True, name="kcurve-solve"
        )
        proc.start()
        child.close()
        sock = socket.socket(fileno=os.dup(parent.fileno()))
        parent.close()
        return proc, sock

    async def _add(self) -> bool:
        """Start one worker and, once it has warmed up, make it available. True on success."""
        task = asyncio.current_task()
        if task is not None:
            self._adding.add(task)
        try:
            return await self._start_one()
        finally:
            if task is not None:
                self._adding.discard(task)

    async def _start_one(self) -> bool:
        failures = 0
        while not self._closing:
            proc, sock = await asyncio.to_thread(self._spawn)
            if self._closing:
                sock.close()
                proc.kill()
                await asyncio.to_thread(proc.join, EXIT_GRACE)
                return False
            reader, writer = await asyncio.open_unix_connection(sock=sock, limit=STREAM_LIMIT)
            worker = _Worker(proc, reader, writer)
            self._starting.add(worker)
            try:
                hello = await asyncio.wait_for(_read_frame(reader), self.start_timeout)
                if hello != READY:
                    raise WorkerDied(f"unexpected first frame {hello[:20]!r}")
            except (OSError, EOFError, TimeoutError, WorkerDied) as exc:
                self._kill(worker)
                if self._closing:  # close() killed it while it warmed up
                    return False
                failures += 1
                log.error("solve worker failed to start", extra={"error": repr(exc), "failures": failures})
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(self._closed.wait(), min(2.0**failures, 30.0))
                continue
            finally:
                self._starting.discard(worker)
            if self._closing:
                self._kill(worker)
                return False
            self._workers.add(worker)
            asyncio.get_running_loop().add_reader(proc.sentinel, self._lost, worker)
            self._background(self._answers(worker))
            self._assign()
            return True
        return False

    def _kill(self, worker: _Worker) -> None:
        worker.dead = True
        if worker.proc.is_alive():
            worker.proc.kill()
        worker.writer.close()
        self._background(asyncio.to_thread(worker.proc.join, EXIT_GRACE))

    async def _answers(self, worker: _Worker) -> None:
        """Read ``worker``'s answers in order, completing its calls; on EOF it is lost."""
        try:
            while True:
                data = await _read_frame(worker.reader)
                call = worker.line.popleft()
                if not call.future.done():
                    try:
                        call.future.set_result(pickle.loads(data))
                    except Exception as exc:  # noqa: BLE001 - e.g. an exception class that does not unpickle
                        call.future.set_result(
                            (False, RuntimeError(f"the answer could not be read: {exc!r}"))
                        )
                self._assign()
        except (OSError, EOFError, IndexError):
            self._lost(worker)

    def _lost(self, worker: _Worker) -> None:
        """``worker`` ended (died, or was killed): fail its running call, requeue the others."""
        if worker.dead and worker not in self._workers:
            return
        self._workers.discard(worker)
        with contextlib.suppress(Exception):
            asyncio.get_running_loop().remove_reader(worker.proc.sentinel)
        killed = worker.dead  # killed by us (a timeout) rather than found dead
        self._kill(worker)
        if worker.line:
            head = worker.line.popleft()
            if not head.future.done():
                head.future.set_exception(
                    WorkerDied(f"worker {worker.proc.pid} exited ({worker.proc.exitcode})")
                )
            # the calls behind it never started (a worker reads one only after answering)
            self._queue.extendleft(reversed(worker.line))
            worker.line.clear()
        if self._closing:
            return
        self.restarts += 1
        WORKER_RESTARTS.inc()
        if not killed:
            log.warning("solve worker died; starting a replacement",
                        extra={"pid": worker.proc.pid, "exitcode": worker.proc.exitcode,
                               "restarts": self.restarts})  # fmt: skip
        self._background(self._add())
        self._assign()

    def _assign(self) -> None:
        """Write waiting calls to the least loaded live workers, up to ``depth`` each."""
        while self._queue:
            live = [w for w in self._workers
                    if not w.dead and len(w.line) < self.depth and all(c.brief for c in w.line)]  # fmt: skip
            if not live:
                return
            worker = min(live, key=lambda w: len(w.line))
            call = self._queue.popleft()
            if call.future.done() or (call.started is not None and call.started.cancelled()):
                continue  # timed out or cancelled while it waited
            if call.started is not None and not call.started.done():
                call.started.set_result(None)
            call.worker = worker
            worker.line.append(call)
            worker.writer.write(call.payload)

    async def run(
        self,
        fn: Callable[..., T],
        *args: Any,
        timeout: float | None = None,
        brief: bool = False,
        count_waiting: bool = True,
    ) -> T:
        """``fn(*args)`` in a worker; its exception is raised here.

        ``brief``: the call takes milliseconds, so another may be written behind it.
        Raises :class:`WorkerDied` if the worker's process ends during the call and
        ``TimeoutError`` after ``timeout`` seconds (counted from the call, waiting included,
        or with ``count_waiting=False`` from when a worker takes it: a batch of many calls
        queued at once; a worker still running the call then is killed and replaced).
        """
        payload = _frame(pickle.dumps((fn, args), protocol=pickle.HIGHEST_PROTOCOL))
        loop = asyncio.get_running_loop()
        call = _Call(
            payload, loop.create_future(), brief, started=None if count_waiting else loop.create_future()
        )
        self._queue.append(call)
        self._assign()
        if call.started is not None:
            await call.started  # a cancelled wait cancels it, and _assign drops the call
        try:
            async with asyncio.timeout(timeout):  # on expiry the future is cancelled, as wait_for did
                ok, value = await call.future
        except TimeoutError:
            worker = call.worker
            if worker is not None and worker.line and worker.line[0] is call:
                worker.dead = True  # killed for the timeout, not found dead
                self._lost(worker)
            raise
        if not ok:
            raise value
        return value  # type: ignore[no-any-return]

    async def close(self) -> None:
        """Close every worker's pipe (it exits), wait for them, kill the stragglers."""
        self._closing = True
        self._closed.set()
        starting = list(self._starting)
        for worker in starting:  # their start then ends at once, cleaning up
            self._kill(worker)
        for task in list(self._tasks):
            if task not in self._adding:
                task.cancel()
        await asyncio.gather(*list(self._adding), return_exceptions=True)
        await asyncio.gather(*(asyncio.to_thread(w.proc.join, EXIT_GRACE) for w in starting))
        workers = list(self._workers)
        self._workers.clear()
        waiting = [*self._queue, *(c for w in workers for c in w.line)]
        self._queue.clear()
        for call in waiting:  # none once the server has drained its requests
            # its caller awaits the start if it has not started, else the answer
            fut = call.started if call.started is not None and not call.started.done() else call.future
            if not fut.done():
                fut.set_exception(WorkerDied("the pool is shutting down"))
        for w in workers:
            w.dead = True
            with contextlib.suppress(Exception):
                asyncio.get_running_loop().remove_reader(w.proc.sentinel)
            w.writer.close()
        await asyncio.gather(*(asyncio.to_thread(w.proc.join, EXIT_GRACE) for w in workers))
        for w in workers:
            if w.proc.is_alive():
                w.proc.kill()
                w.proc.join(1.0)
