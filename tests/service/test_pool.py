"""The solve pool (service.pool) on its own: answers, errors, deaths, timeouts, cancellation.

The workers are real spawned processes (no initializer, so they start in a fraction of a
second); the calls are stdlib functions, importable in the child.
"""

from __future__ import annotations

import asyncio
import operator
import os
import signal
import time
from collections.abc import Awaitable, Callable
from typing import Any

import pytest

from service.pool import WorkerDied, WorkerPool


def run(body: Callable[[WorkerPool], Awaitable[Any]], size: int = 1) -> Any:
    async def main() -> Any:
        pool = WorkerPool(size)
        await pool.start()
        await asyncio.wait_for(pool.ready.wait(), 60)
        try:
            return await body(pool)
        finally:
            await pool.close()

    return asyncio.run(main())


async def until(check: Callable[[], bool], seconds: float = 30.0) -> None:
    deadline = time.monotonic() + seconds
    while not check():
        assert time.monotonic() < deadline, "condition not met in time"
        await asyncio.sleep(0.02)


def test_answers_come_back_and_exceptions_are_raised_with_their_type():
    async def body(pool: WorkerPool) -> None:
        assert await pool.run(operator.add, 2, 3) == 5
        big = b"x" * (3 * 1024 * 1024)  # larger than a pipe buffer both ways
        assert await pool.run(operator.add, big, b"y") == big + b"y"
        with pytest.raises(ZeroDivisionError):
            await pool.run(operator.truediv, 1, 0)
        # the worker survives its call's exception
        assert await pool.run(os.getpid) == pool.pids[0]

    run(body)


def test_calls_run_in_parallel_on_every_worker():
    async def body(pool: WorkerPool) -> None:
        assert len(set(pool.pids)) == 2
        started = time.monotonic()
        await asyncio.gather(*(pool.run(time.sleep, 0.5) for _ in range(2)))
        assert time.monotonic() - started < 0.95  # two half-second calls at once, not one after the other

    run(body, size=2)


def test_a_worker_killed_mid_call_raises_workerdied_and_is_replaced():
    async def body(pool: WorkerPool) -> None:
        (old,) = pool.pids
        call = asyncio.ensure_future(pool.run(time.sleep, 5))
        await asyncio.sleep(0.3)
        os.kill(old, signal.SIGKILL)
        with pytest.raises(WorkerDied):
            await asyncio.wait_for(call, 5)  # at once, not after the 5 s sleep
        assert await asyncio.wait_for(pool.run(os.getpid), 30) != old
        assert pool.restarts == 1

    run(body)


def test_an_idle_worker_that_dies_is_replaced_before_the_next_call():
    async def body(pool: WorkerPool) -> None:
        (old,) = pool.pids
        os.kill(old, signal.SIGKILL)
        await until(lambda: pool.restarts == 1)
        assert await asyncio.wait_for(pool.run(os.getpid), 30) not in (old, None)

    run(body)


def test_a_call_past_its_timeout_is_stopped_and_its_worker_replaced():
    async def body(pool: WorkerPool) -> None:
        (old,) = pool.pids
        started = time.monotonic()
        with pytest.raises(TimeoutError):
            await pool.run(time.sleep, 30, timeout=0.3)
        assert time.monotonic() - started < 2.0
        await until(lambda: not _alive(old))  # killed, not left running the 30 s call
        assert await asyncio.wait_for(pool.run(os.getpid), 30) != old

    run(body)


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def test_a_cancelled_call_lets_its_worker_finish_and_serve_again():
    async def body(pool: WorkerPool) -> None:
        (old,) = pool.pids
        call = asyncio.ensure_future(pool.run(time.sleep, 0.3))
        await asyncio.sleep(0.1)
        call.cancel()
        with pytest.raises(asyncio.CancelledError):
            await call
        # the same worker takes the next call once it has finished the cancelled one
        assert await asyncio.wait_for(pool.run(os.getpid), 10) == old
        assert pool.restarts == 0

    run(body)


def test_a_call_waiting_behind_a_lost_one_runs_on_the_replacement():
    async def body(pool: WorkerPool) -> None:
        (old,) = pool.pids
        first = asyncio.ensure_future(pool.run(time.sleep, 5))
        await asyncio.sleep(0.1)
        second = asyncio.ensure_future(pool.run(os.getpid))  # written behind the first
        await asyncio.sleep(0.2)
        os.kill(old, signal.SIGKILL)
        with pytest.raises(WorkerDied):
            await asyncio.wait_for(first, 5)
        # the second had not started: it is not failed but run by the new worker
        assert await asyncio.wait_for(second, 30) not in (old, None)

    run(body)


def test_a_timeout_kills_only_the_running_call_and_the_next_one_is_served():
    async def body(pool: WorkerPool) -> None:
        (old,) = pool.pids
        runaway = asyncio.ensure_future(pool.run(time.sleep, 30, timeout=0.5))
        await asyncio.sleep(0.1)
        behind = asyncio.ensure_future(pool.run(os.getpid, timeout=60))
        with pytest.raises(TimeoutError):
            await runaway
        assert await asyncio.wait_for(behind, 30) != old

    run(body)


def test_no_call_is_written_behind_one_that_is_not_brief():
    async def body(pool: WorkerPool) -> None:
        long = asyncio.ensure_future(pool.run(time.sleep, 0.6))  # not brief: runs alone
        await asyncio.sleep(0.1)
        started = time.monotonic()
        quick = asyncio.ensure_future(pool.run(os.getpid, brief=True))
        await asyncio.sleep(0.1)
        (w,) = pool._workers
        assert len(w.line) == 1  # the quick call waits in the pool's queue, not in the worker's pipe
        await long
        await quick
        assert time.monotonic() - started >= 0.35
        # behind a brief call another is written at once
        first = asyncio.ensure_future(pool.run(time.sleep, 0.3, brief=True))
        await asyncio.sleep(0.05)
        second = asyncio.ensure_future(pool.run(os.getpid))
        await asyncio.sleep(0.05)
        assert len(w.line) == 2
        await asyncio.gather(first, second)

    run(body)


def test_closing_fails_the_calls_still_waiting_instead_of_leaving_them_hanging():
    async def main() -> None:
        pool = WorkerPool(1)
        await pool.start()
        await asyncio.wait_for(pool.ready.wait(), 60)
        running = asyncio.ensure_future(pool.run(time.sleep, 0.5))
        waiting = asyncio.ensure_future(pool.run(os.getpid))
        await asyncio.sleep(0.1)
        await pool.close()
        for call in (running, waiting):
            with pytest.raises(WorkerDied):
                await asyncio.wait_for(call, 5)

    asyncio.run(main())


def _native_threads() -> list[int]:
    """In a worker: the thread count of every BLAS library loaded (numpy's and scipy's OpenBLAS)."""
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_info

    return [int(i["num_threads"]) for i in threadpool_info() if i["user_api"] == "blas"]


def test_workers_load_native_libraries_single_threaded(monkeypatch):
    """Each worker is one core's worth of work: BLAS thread pools of its own would spin on the
    other workers' cores (service.pool.NATIVE_THREAD_VARS); an operator's setting is kept."""
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        monkeypatch.delenv(name, raising=False)

    async def body(pool: WorkerPool) -> None:
        threads = await pool.run(_native_threads)
        assert len(threads) >= 1 and all(n == 1 for n in threads), threads

    run(body)
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")

    async def kept(pool: WorkerPool) -> None:
        threads = await pool.run(_native_threads)
        assert 2 in threads or os.cpu_count() == 1, threads

    run(kept)


def test_default_concurrency_is_one_solve_per_core_across_server_processes(monkeypatch):
    """KCURVE_WORKERS server processes share the usable CPUs (a container's CPU limit included,
    solver.cpus): each gets usable CPUs / workers solve slots."""
    from service import settings as st

    monkeypatch.setattr(st, "usable_cpus", lambda: 8)
    assert st.Settings().max_concurrency == 8
    assert st.Settings(workers=2).max_concurrency == 4
    assert st.Settings(workers=3).max_concurrency == 2
    assert st.Settings(workers=16).max_concurrency == 1
    assert st.Settings(workers=2, max_concurrency=8).max_concurrency == 8  # an explicit value stands
    monkeypatch.setenv("KCURVE_WORKERS", "4")
    assert st.Settings().max_concurrency == 2


def test_a_timeout_that_does_not_count_waiting_starts_when_a_worker_takes_the_call():
    async def body(pool: WorkerPool) -> None:
        busy = asyncio.ensure_future(pool.run(time.sleep, 1.0))
        await asyncio.sleep(0.05)
        # waits ~1 s for the only worker, then runs 0.1 s of its 0.5
        await pool.run(time.sleep, 0.1, timeout=0.5, count_waiting=False)
        await busy
        busy = asyncio.ensure_future(pool.run(time.sleep, 1.0))
        await asyncio.sleep(0.05)
        with pytest.raises(TimeoutError):  # counted from the call: the wait alone exceeds it
            await pool.run(time.sleep, 0.1, timeout=0.5)
        await busy

    run(body)


def test_closing_while_workers_warm_up_stops_them_at_once():
    """close() during a (here minute-long) warm-up kills the starting workers and returns,
    leaving no process, socket or task behind (unclosed ones would fail the test as warnings)."""
    from tests.service.batch_work import slow_start

    async def main() -> None:
        pool = WorkerPool(2, slow_start)
        await pool.start()
        await until(lambda: len(pool._starting) == 2)
        procs = [w.proc for w in pool._starting]
        started = time.monotonic()
        await pool.close()
        assert time.monotonic() - started < 10
        assert not pool.ready.is_set() and not any(p.is_alive() for p in procs)

    asyncio.run(main())


def test_a_worker_that_warms_up_past_its_start_timeout_is_killed_and_started_again():
    """A worker whose initializer runs past ``start_timeout`` counts as failed: it is killed,
    the failure logged, and a new one started (the pool is not ready meanwhile)."""
    from tests.service.batch_work import slow_start

    async def main() -> None:
        pool = WorkerPool(1, slow_start, start_timeout=0.5)
        await pool.start()
        await until(lambda: len(pool._starting) == 1)
        first = next(iter(pool._starting)).proc
        await until(lambda: not first.is_alive(), 10)  # killed after 0.5 s, not after its minute
        await until(lambda: len(pool._starting) == 1 and next(iter(pool._starting)).proc is not first, 10)
        assert not pool.ready.is_set()
        await pool.close()

    asyncio.run(main())


def test_the_service_pool_takes_its_start_timeout_from_the_settings(monkeypatch):
    """KCURVE_WORKER_START_TIMEOUT reaches the solve pool the service starts (default 600 s)."""
    from service.runtime import Runtime
    from service.settings import Settings

    assert Settings().worker_start_timeout == 600.0
    monkeypatch.setenv("KCURVE_WORKER_START_TIMEOUT", "42.5")

    async def main() -> None:
        runtime = Runtime(Settings(warmup=False, max_concurrency=1))
        await runtime.start()
        try:
            assert runtime.pool is not None and runtime.pool.start_timeout == 42.5
        finally:
            await runtime.close()

    asyncio.run(main())
