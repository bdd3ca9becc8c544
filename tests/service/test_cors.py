"""CORS is off unless origins are configured, and then answers preflights for those origins only."""

from __future__ import annotations

import asyncio

import httpx

from service.app import create_app
from service.settings import Settings


def preflight(app, origin: str) -> httpx.Response:
    async def go() -> httpx.Response:
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://test") as client:
            return await client.options("/v1/curves", headers={
                "origin": origin, "access-control-request-method": "POST",
                "access-control-request-headers": "content-type",
            })  # fmt: skip

    return asyncio.run(go())


def test_no_cors_headers_by_default():
    resp = preflight(create_app(Settings(warmup=False)), "https://app.example.com")
    assert "access-control-allow-origin" not in resp.headers


def test_configured_origins_get_preflight_answers_others_do_not():
    app = create_app(Settings(warmup=False, cors_origins="https://app.example.com, http://localhost:5173"))
    ok = preflight(app, "https://app.example.com")
    assert ok.status_code == 200
    assert ok.headers["access-control-allow-origin"] == "https://app.example.com"
    assert "POST" in ok.headers["access-control-allow-methods"]
    other = preflight(app, "https://evil.example.net")
    assert other.headers.get("access-control-allow-origin") != "https://evil.example.net"
