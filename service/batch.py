"""``python -m service.batch IN OUT``: convert a folder of sketches and point files to SVG + JSON.

Inputs: images (``.png .jpg .jpeg .webp .bmp .tif .tiff``) are vectorized, ``.json`` files that
are ``/v1/curves`` bodies (an object with ``points``) are fitted; other JSON is not an input. Each output pair is ``<name>.<key>.svg`` and ``<name>.<key>.json`` where
``key`` hashes the input bytes and the options, so a rerun skips what is done (resumable) and
a change of options makes new files; the key does not include kcurve's version, so after an
upgrade ``--force`` converts everything again (replacing the outputs in place). Work runs in a
local process pool by default, or through a running service with ``--url``. A progress line
goes to stderr; failures are listed at the end and written to ``OUT/failures.json``.

The local pool (:class:`service.pool.WorkerPool`, warmed up as the service's workers are) gives
each input at most ``--timeout`` seconds of work, counted from when a worker takes it: past
that its worker is stopped and replaced, and the input is a failure (504, worth a retry);
before that, a vectorize's ``simplify`` stops at half of it and its fit at three quarters
(``SIMPLIFY_SHARE``, ``FIT_SHARE``), so a slow input is written, flagged, rather than lost. A
worker that dies (killed, out of memory) costs only the input it was converting.

Sharding (a Kubernetes Indexed Job, ``deploy/base/batch-job.yaml``): ``--shards N`` splits the
sorted inputs round-robin and ``--shard I`` (default ``$JOB_COMPLETION_INDEX``) takes share I.

Exit status: 0 all converted; 3 some inputs failed deterministically (a 4xx answer: bad file,
limit, degenerate points; retrying will not help); 1 other failures (worth a retry).
"""

from __future__ import annotations

import argparse
import asyncio
import hashlib
import json
import os
import sys
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor, as_completed
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

from solver.cpus import usable_cpus

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".webp", ".bmp", ".tif", ".tiff"}
EXIT_OK, EXIT_RETRY, EXIT_DETERMINISTIC = 0, 1, 3
#: Seconds of work one input may take in the local pool (``--timeout``; 0: no limit). The
#: HTTP mode's requests wait as long; the service's own limit is its KCURVE_REQUEST_TIMEOUT.
TIMEOUT = 120.0
#: ``--width-tolerance``'s default: ``VectorizeOptions.width_tolerance``'s (a test holds them equal; the
#: pipeline is imported only where an image is converted)
WIDTH_TOLERANCE = 0.2
#: The local pool's time budgets of a vectorize, as shares of ``--timeout`` (the service's
#: KCURVE_SIMPLIFY_BUDGET and KCURVE_FIT_BUDGET for a request): past them ``simplify`` tries
#: no more points and the fit inserts no more, so an input near the limit is written, its
#: JSON saying ``simplify_stopped`` / ``fit_stopped``, instead of failing at the timeout.
SIMPLIFY_SHARE = 0.5
FIT_SHARE = 0.75
#: HTTP mode: how often a 503 or a failed connection is retried, and the longest wait before one (s).
RETRIES = 4
RETRY_WAIT = 30.0


@dataclass(frozen=True, slots=True)
class Job:
    """One input file and where its outputs go."""

    source: Path
    svg: Path
    json: Path
    kind: str  # "vectorize" | "curves"


@dataclass(frozen=True, slots=True)
class Outcome:
    """What became of one job: ``ok``, or a failure with its status and detail."""

    job: Job
    ok: bool
    status: int = 200
    detail: str = ""
    retries: int = 0  # HTTP mode: requests repeated after a 503 or a failed connection


def options_of(args: argparse.Namespace) -> dict[str, Any]:
    """The vectorize options the outputs depend on (part of the output key)."""
    options: dict[str, Any] = {"mode": args.mode, "detector": args.detector, "tolerance": args.tolerance,
                               "family": args.family}  # fmt: skip
    if args.simplify:  # only when asked: the keys of outputs made without it stay as they were
        options["simplify"] = True
    if args.ink != "dark":  # likewise
        options["ink"] = args.ink
    if args.width_tolerance != WIDTH_TOLERANCE:  # likewise
        options["width_tolerance"] = args.width_tolerance
    if args.flatten:  # likewise
        options["flatten"] = True
    return options


def is_curve_file(path: Path) -> bool:
    """A ``.json`` file that is a ``/v1/curves`` body (an object with ``points``); other JSON is not an input."""
    if path.suffix != ".json":
        return False
    try:
        data = json.loads(path.read_bytes())
    except (ValueError, OSError):
        return True  # broken JSON named .json: an input that will fail, and be reported
    return isinstance(data, dict) and "points" in data


def plan(src: Path, out: Path, options: dict[str, Any], shard: int, shards: int) -> list[Job]:
    """Every input of ``src`` in this shard, with output paths keyed by input bytes and options."""
    files = sorted(
        p for p in src.rglob("*") if p.is_file() and (p.suffix.lower() in IMAGE_SUFFIXES or is_curve_file(p))
    )
    mine = [p for i, p in enumerate(files) if i % shards == shard]
    opts = json.dumps(options, sort_keys=True).encode()
    jobs = []
    for p in mine:
        key = hashlib.sha256(p.read_bytes() + b"\0" + opts).hexdigest()[:16]
        rel = p.relative_to(src).with_suffix("")
        base = out / rel.parent / f"{rel.name}.{key}"
        kind = "curves" if p.suffix == ".json" else "vectorize"
        jobs.append(Job(p, base.parent / (base.name + ".svg"), base.parent / (base.name + ".json"), kind))
    return jobs


def _write(job: Job, result: dict[str, Any]) -> None:
    job.svg.parent.mkdir(parents=True, exist_ok=True)
    svg = result["svg"]["document"] if isinstance(result["svg"], dict) else result["svg"]
    for path, text in ((job.svg, svg), (job.json, json.dumps(result))):
        tmp = path.with_name(path.name + ".part")
        tmp.write_text(text)
        tmp.replace(path)  # whole files only: an interrupted run leaves no half output


def run_local(job: Job, options: dict[str, Any], budget: float | None = None) -> Outcome:
    """Convert one input in this process (the pool's worker function).

    ``budget``: the seconds the input may take (``--timeout``; None: no limit), of which a
    vectorize gives ``simplify`` SIMPLIFY_SHARE and the fit FIT_SHARE.
    """
    from service import imaging
    from service.problems import ServiceError
    from service.settings import get_settings
    from solver.errors import SolverError

    settings = get_settings()
    try:
        if job.kind == "vectorize":
            from solver.raster.pipeline import VectorizeOptions, vectorize

            ground = imaging.ground_for(options.get("ink", "dark"))
            gray, _ = imaging.decode(job.source.read_bytes(), settings.max_image_pixels, ground)
            try:
                opts = VectorizeOptions(**options, max_paths=settings.max_paths,
                                        thinning_budget=settings.thinning_budget)  # fmt: skip
                if budget is not None:
                    opts = replace(opts, simplify_budget=SIMPLIFY_SHARE * budget, fit_budget=FIT_SHARE * budget)
                result = vectorize(gray, opts)
            except ValueError as exc:  # more ink components or traced paths than KCURVE_MAX_PATHS
                return Outcome(job, False, 413, str(exc))
        else:
            import solver
            from service.schemas import CurveRequest

            body = CurveRequest.model_validate_json(job.source.read_bytes())
            kwargs = body.to_solver()
            output = kwargs.pop("output", "native")
            result = solver.fit(**kwargs).to_json(output)
    except ServiceError as exc:
        return Outcome(job, False, exc.status, exc.detail)
    except SolverError as exc:
        return Outcome(job, False, 422, str(exc))
    except ValueError as exc:  # pydantic validation
        return Outcome(job, False, 422, str(exc).splitlines()[0])
    _write(job, result)
    return Outcome(job, True)


def warm_worker() -> None:
    """Start a local pool worker as the service's start (kernels, model warmed up).

    An input's timeout then counts its own work, not the first input's compiling.
    """
    from service.runtime import warm

    warm()


async def convert_local(
    jobs: list[Job],
    options: dict[str, Any],
    workers: int,
    timeout: float | None,
    done: Callable[[Outcome], None],
    work: Callable[[Job, dict[str, Any]], Outcome] = run_local,
    initializer: Callable[[], None] | None = warm_worker,
) -> list[Outcome]:
    """Run ``work(job, options)`` for every job in a pool of ``workers`` processes.

    ``done`` is called with each outcome as it comes (in completion order); the outcomes are
    returned.

    An input still running after ``timeout`` seconds on its worker (None: no limit) has the
    worker replaced and is a 504 failure; one whose worker died is a failure with status 0.
    """
    from service.pool import WorkerDied, WorkerPool

    pool = WorkerPool(max(1, min(workers, len(jobs))), initializer)
    await pool.start()

    async def one(job: Job) -> Outcome:
        try:
            return await pool.run(work, job, options, timeout=timeout, count_waiting=False)
        except TimeoutError:
            return Outcome(
                job, False, 504, f"took longer than {timeout:g} s (--timeout); its worker was stopped"
            )
        except WorkerDied as exc:
            return Outcome(job, False, 0, f"the worker process died while converting it: {exc}")
        except Exception as exc:  # noqa: BLE001 - a failure to report, not to hide
            return Outcome(job, False, 0, f"worker failed: {exc!r}")

    outcomes: list[Outcome] = []
    pending = iter(jobs)
    running: set[asyncio.Task[Outcome]] = set()
    try:
        while True:
            # a few calls ahead of the workers, not one task per input (folders of 100,000)
            for job in pending:
                running.add(asyncio.ensure_future(one(job)))
                if len(running) >= 2 * pool.size:
                    break
            if not running:
                break
            finished, running = await asyncio.wait(running, return_when=asyncio.FIRST_COMPLETED)
            for task in finished:
                outcomes.append(task.result())
                done(outcomes[-1])
    finally:
        for task in running:
            task.cancel()
        await pool.close()
    return outcomes


def _retry_wait(resp: Any, attempt: int) -> float:
    """Seconds before retry ``attempt`` (0-based): the answer's Retry-After, else 0.5 × 2^attempt; at most RETRY_WAIT."""
    try:
        wait = float(resp.headers["retry-after"]) if resp is not None else 0.5 * 2**attempt
    except (KeyError, ValueError):
        wait = 0.5 * 2**attempt
    return min(max(wait, 0.0), RETRY_WAIT)


def run_remote(job: Job, options: dict[str, Any], url: str, timeout: float | None = TIMEOUT) -> Outcome:
    """Convert one input through a running service's HTTP API.

    A 503 (the service at its concurrency limit, or a worker lost) and a failed connection are
    retried, up to RETRIES times, after the answer's Retry-After (a connection: 0.5, 1, 2… s);
    a request that timed out is not (it would take as long again).
    """
    import httpx

    data = job.source.read_bytes()
    if job.kind == "vectorize":
        target = f"{url}/v1/vectorize"
        query = {k: str(v) for k, v in options.items()}
        headers = {"content-type": "application/octet-stream"}
    else:
        target, query, headers = f"{url}/v1/curves", {}, {"content-type": "application/json"}
    for attempt in range(RETRIES + 1):
        try:
            resp = httpx.post(target, params=query, content=data, headers=headers, timeout=timeout)
        except httpx.HTTPError as exc:
            if isinstance(exc, httpx.TimeoutException) and not isinstance(exc, httpx.ConnectTimeout):
                return Outcome(job, False, 0, f"request timed out after {timeout} s ({exc!r})", attempt)
            if attempt == RETRIES:  # a connection that failed, or timed out, every time
                return Outcome(job, False, 0, f"request failed: {exc}", attempt)
            time.sleep(_retry_wait(None, attempt))
            continue
        if resp.status_code == 503 and attempt < RETRIES:
            time.sleep(_retry_wait(resp, attempt))
            continue
        break
    if resp.status_code != 200:
        try:
            detail = resp.json().get("detail", resp.text[:200])
        except ValueError:
            detail = resp.text[:200]
        return Outcome(job, False, resp.status_code, detail, attempt)
    _write(job, resp.json())
    return Outcome(job, True, retries=attempt)


class Progress:
    """A one-line progress bar on stderr."""

    def __init__(self, total: int, skipped: int) -> None:
        self.total, self.done, self.failed, self.skipped = total, 0, 0, skipped
        self.start = time.monotonic()

    def step(self, ok: bool) -> None:
        """Count one finished job and redraw."""
        self.done += 1
        self.failed += not ok
        width = 30
        filled = int(width * self.done / max(self.total, 1))
        rate = self.done / max(time.monotonic() - self.start, 1e-9)
        sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} "
                         f"failed {self.failed} skipped {self.skipped} ({rate:.1f}/s)")  # fmt: skip
        sys.stderr.flush()


def main(argv: list[str] | None = None) -> int:
    """Parse the command line, convert, summarise; the exit status is described in the module docstring."""
    parser = argparse.ArgumentParser(prog="python -m service.batch", description=__doc__.splitlines()[0])
    parser.add_argument("input", type=Path, help="folder of images and/or /v1/curves JSON files")
    parser.add_argument("output", type=Path, help="folder for <name>.<key>.svg and .json")
    parser.add_argument(
        "--url", help="use a running service (e.g. http://localhost:8080) instead of a local pool"
    )
    parser.add_argument("--jobs", type=int, default=usable_cpus(),
                        help="parallel conversions (default: the usable CPUs, a container's CPU limit included)")
    parser.add_argument("--mode", default="auto", choices=["auto", "outline", "centerline"])
    parser.add_argument("--detector", default="classical", choices=["classical", "learned"])
    parser.add_argument("--ink", default="dark", choices=["dark", "light", "auto"],
                        help="dark ink on a light ground (default), light on dark, or auto (from the border)")  # fmt: skip
    parser.add_argument("--flatten", action="store_true",
                        help="even out an unevenly lit ground before the threshold (photographed pages; see /v1/vectorize)")  # fmt: skip
    parser.add_argument("--tolerance", type=float, default=1.0)
    parser.add_argument("--width-tolerance", type=float, default=WIDTH_TOLERANCE,
                        help=f"thin ink: each path's tolerance at most this x its width (default {WIDTH_TOLERANCE:g}; "
                        "0: --tolerance alone; see /v1/vectorize)")  # fmt: skip
    parser.add_argument("--family", default="kappa", choices=["kappa", "epsilon", "epsilon-trig", "rational"])
    parser.add_argument(
        "--simplify",
        action="store_true",
        help="fewest points within tolerance, polished (3-13x slower; see /v1/vectorize)",
    )
    parser.add_argument(
        "--timeout", type=float, default=TIMEOUT,
        help=f"seconds one input may take (default {TIMEOUT:g}; 0: no limit); in the local pool its worker "
        "is then stopped and the input reported as failed",
    )  # fmt: skip
    parser.add_argument(
        "--force", action="store_true",
        help="convert every input again, replacing its outputs (the key hashes input and options, not the "
        "kcurve version: after an upgrade, outputs made before it are otherwise kept)",
    )  # fmt: skip
    parser.add_argument("--shards", type=int, default=int(os.environ.get("KCURVE_SHARDS", "1")))
    parser.add_argument("--shard", type=int, default=int(os.environ.get("JOB_COMPLETION_INDEX", "0")))
    args = parser.parse_args(argv)
    if not args.input.is_dir():
        parser.error(f"{args.input} is not a folder")
    if args.jobs < 1:
        parser.error("--jobs must be at least 1")
    if args.timeout < 0:
        parser.error("--timeout must be 0 (no limit) or more")
    if not 0 <= args.shard < args.shards:
        parser.error(f"--shard {args.shard} is not in [0, {args.shards})")
    options = options_of(args)
    jobs = plan(args.input, args.output, options, args.shard, args.shards)
    todo = jobs if args.force else [j for j in jobs if not (j.svg.exists() and j.json.exists())]
    progress = Progress(len(todo), len(jobs) - len(todo))
    print(f"{len(jobs)} inputs in shard {args.shard}/{args.shards}: {len(todo)} to convert, "
          f"{len(jobs) - len(todo)} already done", file=sys.stderr)  # fmt: skip
    timeout = args.timeout or None
    if args.url:
        outcomes: list[Outcome] = []
        with ThreadPoolExecutor(args.jobs) as pool:
            futures: list[Future[Outcome]] = [
                pool.submit(run_remote, j, options, args.url.rstrip("/"), timeout) for j in todo
            ]
            for fut in as_completed(futures):
                try:
                    outcome = fut.result()
                except Exception as exc:  # noqa: BLE001 - e.g. an answer that is not JSON: reported
                    outcome = Outcome(todo[futures.index(fut)], False, 0, f"failed: {exc!r}")
                outcomes.append(outcome)
                progress.step(outcome.ok)
    elif todo:
        # spawned workers (service.pool), each loading its libraries single-threaded
        # (service.pool.NATIVE_THREAD_VARS): the pool already puts one job on each core
        outcomes = asyncio.run(
            convert_local(todo, options, args.jobs, timeout, lambda o: progress.step(o.ok),
                          work=partial(run_local, budget=timeout))
        )
    else:
        outcomes = []
    if todo:
        sys.stderr.write("\n")
    failed = [o for o in outcomes if not o.ok]
    args.output.mkdir(parents=True, exist_ok=True)
    (args.output / "failures.json").write_text(json.dumps(
        [{"input": str(o.job.source), "status": o.status, "detail": o.detail} for o in failed], indent=2))  # fmt: skip
    retries = sum(o.retries for o in outcomes)
    print(f"converted {len(outcomes) - len(failed)}, skipped {len(jobs) - len(todo)}, failed {len(failed)}"
          + (f" (requests retried after a 503 or a failed connection: {retries})" if retries else ""),
          file=sys.stderr)  # fmt: skip
    for o in failed:
        print(f"  {o.job.source}: {o.status or 'error'} {o.detail}", file=sys.stderr)
    if not failed:
        return EXIT_OK
    return EXIT_DETERMINISTIC if all(400 <= o.status < 500 for o in failed) else EXIT_RETRY


if __name__ == "__main__":
    raise SystemExit(main())
