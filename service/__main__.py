"""``python -m service``: run the server on KCURVE_HOST:KCURVE_PORT (default 0.0.0.0:8080).

SIGTERM (and SIGINT) stop it gracefully: the listener closes, in-flight requests finish (up to
30 s), and the process exits 0. uvicorn would re-raise the signal after its graceful shutdown
(exit status −15); a stop that went as planned is a success, so the single-process server
does not.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Generator

import uvicorn

from service.observability import log_config
from service.settings import get_settings

GRACE_SECONDS = 30


class GracefulServer(uvicorn.Server):
    """uvicorn's server, minus re-raising the stop signal once it has shut down."""

    @contextlib.contextmanager
    def capture_signals(self) -> Generator[None, None, None]:
        """Handle SIGINT/SIGTERM as a graceful stop; restore the old handlers after."""
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        saved = {sig: signal.signal(sig, self.handle_exit) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield
        finally:
            for sig, handler in saved.items():
                signal.signal(sig, handler)


def main() -> None:
    """Start uvicorn with the configured host, port, workers and log level."""
    s = get_settings()
    options = {
        "host": s.host,
        "port": s.port,
        "log_level": s.log_level,
        "log_config": log_config(s.log_level),
        "access_log": False,  # service.limits logs one JSON line per request, with its id
        "proxy_headers": False,
        "timeout_graceful_shutdown": GRACE_SECONDS,
    }
    if s.workers > 1:
        uvicorn.run("service.app:app", workers=s.workers, **options)  # type: ignore[arg-type]
        return
    GracefulServer(uvicorn.Config("service.app:app", **options)).run()  # type: ignore[arg-type]


if __name__ == "__main__":
    main()
