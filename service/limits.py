"""Limits enforced before any work: body size (ASGI middleware), solve slots, request ids."""

from __future__ import annotations

import asyncio
import logging
import re
import time
import uuid
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

from service.observability import IN_FLIGHT, observe_request
from service.problems import PROBLEM_JSON, raw_problem

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

access = logging.getLogger("kcurve.access")

_REQUEST_ID = re.compile(r"^[A-Za-z0-9._:-]{1,128}$")


class RequestContext:
    """Pure ASGI middleware: request id (accepted from ``X-Request-ID`` or made) and body limit.

    The body of a request is read here, up to ``max_body_bytes``, before routing: a larger
    ``Content-Length`` or a stream that grows past the limit is answered 413 at once, and a
    body that has not fully arrived ``body_timeout`` seconds after the headers (a slow-loris
    client) is answered 408.
    """

    def __init__(self, app: ASGIApp, max_body_bytes: int, body_timeout: float = 10.0) -> None:
        self.app = app
        self.max_body_bytes = max_body_bytes
        self.body_timeout = body_timeout

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Tag the request, bound its body, pass it on."""
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
        given = headers.get("x-request-id", "")
        rid = given if _REQUEST_ID.match(given) else uuid.uuid4().hex
        scope.setdefault("state", {})["request_id"] = rid

        started = time.perf_counter()
        status = 0

        async def send_with_id(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = int(message["status"])
                message.setdefault("headers", [])
                message["headers"] = [*message["headers"], (b"x-request-id", rid.encode())]
            await send(message)
            if message["type"] == "http.response.body" and not message.get("more_body", False):
                seconds = time.perf_counter() - started
                path = str(scope.get("path", ""))
                observe_request(path, str(scope.get("method", "")), status, seconds)
                access.info("request", extra={"request_id": rid, "method": scope.get("method"), "path": path,
                                              "status": status, "ms": round(seconds * 1e3, 3)})  # fmt: skip

        if scope.get("method") not in ("POST", "PUT", "PATCH"):
            await self.app(scope, receive, send_with_id)
            return
        length = headers.get("content-length")
        if length is not None and (not length.isdigit() or int(length) > self.max_body_bytes):
            await self._too_large(send_with_id, rid, int(length) if length.isdigit() else -1)
            return
        chunks: list[bytes] = []
        size = 0
        more = True
        # one deadline for the whole body (a context, not wait_for: no task per chunk)
        deadline = asyncio.get_running_loop().time() + self.body_timeout
        while more:
            try:
                async with asyncio.timeout_at(deadline):
                    message = await receive()
            except TimeoutError:
                await self._too_slow(send_with_id, rid, size)
                return
            if message["type"] == "http.disconnect":
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_body_bytes:
                await self._too_large(send_with_id, rid, size)
                return
            chunks.append(chunk)
            more = message.get("more_body", False)
        body = b"".join(chunks)
        sent = False

        async def replay() -> Message:
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send_with_id)

    async def _too_slow(self, send: Send, rid: str, received: int) -> None:
        await _answer(send, 408, raw_problem(
            408, "body-timeout", "Request body too slow",
            f"the body did not arrive within {self.body_timeout} s ({received} bytes received)",
            limit=self.body_timeout, actual=received, field="body", instance=f"urn:kcurve:request:{rid}",
        ))  # fmt: skip

    async def _too_large(self, send: Send, rid: str, actual: int) -> None:
        await _answer(send, 413, raw_problem(
            413, "limit-exceeded", "Request exceeds a limit",
            f"the body is larger than {self.max_body_bytes} bytes",
            limit=self.max_body_bytes, actual=actual, field="body", instance=f"urn:kcurve:request:{rid}",
        ))  # fmt: skip


async def _answer(send: Send, status: int, payload: bytes) -> None:
    """Send a problem answer from the middleware and close the connection."""
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", PROBLEM_JSON.encode()),
                            (b"content-length", str(len(payload)).encode()),
                            (b"connection", b"close")]})  # fmt: skip
    await send({"type": "http.response.body", "body": payload})


class SolveSlots:
    """Bounded admission for CPU-bound solves: ``capacity`` running plus ``queue`` waiting.

    Admission is decided at once (no unbounded queue): beyond capacity + queue the caller
    gets False and answers 503. A slot is released when the solve ends: in a worker process
    when it answers, dies or is killed at the request's timeout; in a thread when the thread
    finishes, even after its request timed out, so timed-out work still counts against the
    limit.
    """

    def __init__(self, capacity: int, queue: int) -> None:
        self.capacity = capacity
        self.queue = queue
        self.in_flight = 0
        self._loop: asyncio.AbstractEventLoop | None = None

    def try_acquire(self) -> bool:
        """Take a place if one is free."""
        if self.in_flight >= self.capacity + self.queue:
            return False
        self.in_flight += 1
        IN_FLIGHT.set(self.in_flight)
        self._loop = asyncio.get_running_loop()
        return True

    def release(self) -> None:
        """Give a place back (on the event loop)."""
        self._release()

    def release_threadsafe(self) -> None:
        """Give a place back (callable from the worker thread)."""
        loop = self._loop
        if loop is not None and not loop.is_closed():
            loop.call_soon_threadsafe(self._release)
        else:
            self._release()

    def _release(self) -> None:
        self.in_flight = max(0, self.in_flight - 1)
        IN_FLIGHT.set(self.in_flight)
