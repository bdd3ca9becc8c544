"""``python -m service``: run the server on KCURVE_HOST:KCURVE_PORT (default 0.0.0.0:8080)."""

from __future__ import annotations

import uvicorn

from service.observability import log_config
from service.settings import get_settings


def main() -> None:
    """Start uvicorn with the configured host, port, workers and log level."""
    s = get_settings()
    uvicorn.run(
        "service.app:app",
        host=s.host,
        port=s.port,
        workers=s.workers,
        log_level=s.log_level,
        log_config=log_config(s.log_level),
        access_log=False,  # service.limits logs one JSON line per request, with its id
        proxy_headers=False,
        timeout_graceful_shutdown=30,
    )


if __name__ == "__main__":
    main()
