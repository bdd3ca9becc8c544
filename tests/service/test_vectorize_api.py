"""POST /v1/vectorize against a live server: both body forms, and every bad-image case."""

from __future__ import annotations

import io
import struct
import zlib

import cv2
import numpy as np
import pytest
from PIL import Image

from tests.raster import images
from tests.service.test_curves import assert_problem

pytestmark = pytest.mark.live


def encode(img: np.ndarray, fmt: str, mode: str | None = None) -> bytes:
    im = Image.fromarray(img)
    if mode:
        im = im.convert(mode)
    buf = io.BytesIO()
    im.save(buf, fmt)
    return buf.getvalue()


def png_header_only(width: int, height: int) -> bytes:
    """A PNG whose header claims width x height, with one tiny compressed row: a bomb's header."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data))
            + kind
            + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
        )

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", ihdr)
        + chunk(b"IDAT", zlib.compress(b"\0" * 64))
        + chunk(b"IEND", b"")
    )


STAR, _ = images.filled_star(300)


def test_raw_png_body_returns_paths_svg_and_timings(client):
    resp = client.post("/v1/vectorize", content=images.png(STAR), headers={"content-type": "image/png"})
    assert resp.status_code == 200, resp.text
    body = resp.json()
    assert len(body["paths"]) == 1 and body["paths"][0]["closed"]
    assert sum(p["kind"] == "corner" for p in body["paths"][0]["points"]) == 10
    assert body["svg"].startswith("<svg") and 'viewBox="0 0 300 300"' in body["svg"]
    assert {"decode", "binarize", "trace", "fit", "export"} <= set(body["timings"])
    assert body["image"]["format"] == "PNG" and body["segments"] == len(body["paths"][0]["segments"])


def test_light_ink_is_traced_as_the_shapes_it_draws(client):
    negative = images.png(255 - STAR)
    for query in ("?ink=light", "?ink=auto"):
        resp = client.post("/v1/vectorize" + query, content=negative, headers={"content-type": "image/png"})
        assert resp.status_code == 200, resp.text
        body = resp.json()
        assert body["image"]["ink"] == "light" and [p["hole"] for p in body["paths"]] == [False]
        assert sum(p["kind"] == "corner" for p in body["paths"][0]["points"]) == 10


def test_flatten_is_a_query_parameter_and_a_form_field(client):
    """An unevenly lit page with ``flatten`` (query or form): its glyphs' outlines, as the evenly lit
    page gives them; without it the answer differs (the dark side is taken for ink)."""
    even = images.small_text("kcurve traces the page", 0.8)
    lit = images.png(images.unevenly_lit(even))
    want = client.post("/v1/vectorize?mode=outline", content=images.png(even), headers={"content-type": "image/png"})
    assert want.status_code == 200, want.text
    query = client.post("/v1/vectorize?mode=outline&flatten=true", content=lit, headers={"content-type": "image/png"})
    form = client.post("/v1/vectorize", files={"image": ("page.png", lit, "image/png")},
                       data={"mode": "outline", "flatten": "true"})  # fmt: skip
    plain = client.post("/v1/vectorize?mode=outline", content=lit, headers={"content-type": "image/png"})
    for resp in (query, form, plain):
        assert resp.status_code == 200, resp.text
    assert len(query.json()["paths"]) == len(form.json()["paths"]) == len(want.json()["paths"])
    assert query.json()["svg"] == form.json()["svg"]
    assert plain.json()["svg"] != query.json()["svg"]


def test_multipart_upload_with_option_fields(client):
    ring = images.ring(200, (100, 100), 60, 8)
    files = {"image": ("ring.png", images.png(ring), "image/png")}
    resp = client.post("/v1/vectorize?mode=outline", files=files, data={"tolerance": "0.5"})
    assert resp.status_code == 200, resp.text
    assert sorted(p["hole"] for p in resp.json()["paths"]) == [False, True]
    resp = client.post("/v1/vectorize", files=files, data={"mode": "centerline"})
    assert [p["kind"] for p in resp.json()["paths"]] == ["centerline"]


@pytest.mark.parametrize(
    ("fmt", "mode"),
    [("JPEG", None), ("WEBP", None), ("BMP", None), ("TIFF", None), ("JPEG", "CMYK"), ("TIFF", "CMYK")],
)
def test_other_formats_and_cmyk_decode(client, fmt, mode):
    resp = client.post(
        "/v1/vectorize", content=encode(STAR, fmt, mode), headers={"content-type": "image/" + fmt.lower()}
    )
    assert resp.status_code == 200, resp.text
    corners = sum(p["kind"] == "corner" for path in resp.json()["paths"] for p in path["points"])
    assert corners == 10


def test_sixteen_bit_png_is_scaled_not_refused(client):
    deep = STAR.astype(np.uint16) * 257
    ok, buf = cv2.imencode(".png", deep)
    resp = client.post("/v1/vectorize", content=buf.tobytes(), headers={"content-type": "image/png"})
    assert resp.status_code == 200, resp.text
    assert resp.json()["image"]["mode"].startswith("I;16")
    assert sum(p["kind"] == "corner" for p in resp.json()["paths"][0]["points"]) == 10


def test_alpha_is_composited_over_white(client):
    # ink drawn only through alpha: black pixels, transparent elsewhere
    rgba = np.zeros((300, 300, 4), np.uint8)
    rgba[:, :, 3] = 255 - STAR
    resp = client.post("/v1/vectorize", content=encode(rgba, "PNG"), headers={"content-type": "image/png"})
    assert resp.status_code == 200, resp.text
    assert len(resp.json()["paths"]) == 1


def test_a_light_shape_on_a_transparent_ground_is_traced_with_light_or_auto_ink(client):
    # a white star drawn only through alpha (a logo on transparency): over white it vanishes
    rgba = np.full((300, 300, 4), 255, np.uint8)
    rgba[:, :, 3] = 255 - STAR
    png = encode(rgba, "PNG")
    for ink in ("light", "auto"):
        resp = client.post(f"/v1/vectorize?ink={ink}", content=png, headers={"content-type": "image/png"})
        assert resp.status_code == 200, resp.text
        body = resp.json()
        assert body["image"]["ink"] == "light" and [p["hole"] for p in body["paths"]] == [False]
        assert sum(p["kind"] == "corner" for p in body["paths"][0]["points"]) == 10
    resp = client.post("/v1/vectorize?ink=dark", content=png, headers={"content-type": "image/png"})
    assert resp.json()["paths"] == []  # dark ink: transparent is white, and so is the star
    # a dark star on transparency reads as dark ink with auto too
    rgba[:, :, :3] = 0
    resp = client.post(
        "/v1/vectorize?ink=auto", content=encode(rgba, "PNG"), headers={"content-type": "image/png"}
    )
    assert resp.json()["image"]["ink"] == "dark" and len(resp.json()["paths"]) == 1


def test_image_bomb_header_is_refused_before_decoding(client):
    resp = client.post(
        "/v1/vectorize", content=png_header_only(50_000, 50_000), headers={"content-type": "image/png"}
    )
    body = assert_problem(resp, 413, "limit-exceeded")
    assert body["field"] == "image" and body["actual"] == 2_500_000_000


def test_an_image_of_more_paths_than_the_limit_is_refused(client):
    """A 1-px checkerboard, specks kept, is one ink component (its cells touch diagonally)
    with a hole per white cell: ~5,000 outlines, beyond KCURVE_MAX_PATHS (2,000), answered
    413 before they are refined (fitting them took ~20 s, the request timeout)."""
    yy, xx = np.mgrid[0:100, 0:100]
    board = np.where((yy + xx) % 2 == 0, 0, 255).astype(np.uint8)
    resp = client.post("/v1/vectorize", params={"speckle": 0, "mode": "outline"}, content=images.png(board),
                       headers={"content-type": "image/png"})  # fmt: skip
    body = assert_problem(resp, 413, "limit-exceeded")
    assert body["field"] == "image" and body["limit"] == 2000
    assert "outlines" in body["detail"] and "the limit is 2000" in body["detail"]


def test_bad_images_get_clear_problems(client):
    png = images.png(STAR)

    def post(data: bytes, ctype: str = "image/png"):
        return client.post("/v1/vectorize", content=data, headers={"content-type": ctype})

    assert assert_problem(post(b""), 422, "invalid-image")["field"] == "image"
    assert assert_problem(post(b"not an image at all"), 415, "unsupported-media-type")["field"] == "image"
    assert assert_problem(post(png[: len(png) // 2]), 422, "invalid-image")["field"] == "image"
    gif = encode(STAR, "GIF")
    assert assert_problem(post(gif, "image/gif"), 415, "unsupported-media-type")["field"] == "image"
    assert_problem(post(png, "application/json"), 415, "unsupported-media-type")
    assert_problem(
        client.post("/v1/vectorize", files={"other": ("a.png", png, "image/png")}), 422, "invalid-image"
    )


def test_options_are_validated_and_unknown_ones_rejected(client):
    png = images.png(STAR)

    def post(q: str):
        return client.post("/v1/vectorize" + q, content=png, headers={"content-type": "image/png"})

    assert_problem(post("?bogus=1"), 422, "validation-error", "/query/bogus")
    assert_problem(post("?mode=sideways"), 422, "validation-error", "/query/mode")
    assert_problem(post("?tolerance=nan"), 422, "validation-error", "/query/tolerance")
    assert_problem(post("?threshold=0"), 422, "validation-error", "/query/threshold")
    assert_problem(post("?ink=grey"), 422, "validation-error", "/query/ink")
    files = {"image": ("a.png", png, "image/png")}
    assert_problem(
        client.post("/v1/vectorize", files=files, data={"colour": "red"}), 422, "validation-error", "/colour"
    )


def test_learned_detector_finds_the_star_corners(client):
    resp = client.post(
        "/v1/vectorize?detector=learned", content=images.png(STAR), headers={"content-type": "image/png"}
    )
    assert resp.status_code == 200, resp.text
    assert sum(p["kind"] == "corner" for p in resp.json()["paths"][0]["points"]) == 10


def _vectorize_in_process(query: str, body: bytes | None = None, **settings: float) -> tuple[dict, dict]:
    """POST a ring (or ``body``, a PNG) to /v1/vectorize?``query`` of an app with ``settings``
    (threads, ASGI): the answer and the served x-kcurve-limits."""
    import asyncio

    import httpx

    from service.app import create_app
    from service.settings import Settings

    body = body if body is not None else images.png(images.ring(200, (100, 100), 60, 8))

    async def ask() -> tuple[dict, dict]:
        app = create_app(Settings(warmup=False, executor="thread", **settings))
        async with app.router.lifespan_context(app):
            transport = httpx.ASGITransport(app=app)
            async with httpx.AsyncClient(transport=transport, base_url="http://kcurve") as c:
                resp = await c.post(f"/v1/vectorize?{query}", content=body, headers={"content-type": "image/png"})
                assert resp.status_code == 200, resp.text
                limits = (await c.get("/openapi.json")).json()["components"]["x-kcurve-limits"]
                return resp.json(), limits

    return asyncio.run(ask())


def _budget_runs(query: str, setting: str) -> tuple[dict, dict]:
    """The answers with the budget ``setting`` all but zero and with a minute; each run's limits say which."""
    answers = []
    for seconds in (1e-9, 60.0):
        answer, limits = _vectorize_in_process(query, **{setting: seconds})
        assert limits[f"{setting}_seconds"] == seconds
        answers.append(answer)
    return answers[0], answers[1]


def test_simplify_budget_setting_reaches_the_fit_and_the_answer_says_it_stopped():
    """In process (threads, ASGI): KCURVE_SIMPLIFY_BUDGET bounds `simplify`, and the answer flags it."""
    stopped, finished = _budget_runs("mode=outline&simplify=true&tolerance=0.5", "simplify_budget")
    assert stopped["simplify_stopped"] and all(p["diagnostics"]["simplify_stopped"] for p in stopped["paths"])
    assert all(p["diagnostics"]["within_tolerance"] for p in stopped["paths"])
    assert not finished["simplify_stopped"]
    assert not any(p["diagnostics"]["simplify_stopped"] for p in finished["paths"])
    assert finished["segments"] <= stopped["segments"]


def test_thinning_budget_setting_reaches_auto_and_the_paths_say_it(shared_dir):
    """In process (threads, ASGI): KCURVE_THINNING_BUDGET is served in x-kcurve-limits, and below
    the cost of a thick component's full skeleton its reduced copy decides, as each path says."""
    import cv2

    horse = cv2.imread(str(shared_dir / "raster-samples" / "sk_horse.png"), cv2.IMREAD_GRAYSCALE)
    body = images.png(cv2.resize(horse, None, fx=2, fy=2, interpolation=cv2.INTER_CUBIC))
    past, limits = _vectorize_in_process("mode=auto", body, thinning_budget=1.0)
    assert limits["thinning_budget_pixel_passes"] == 1.0
    assert all("reduced copy" in p["diagnostics"]["notes"][0] for p in past["paths"])
    within, limits = _vectorize_in_process("mode=auto", body)
    assert limits["thinning_budget_pixel_passes"] == 1.5e9
    assert not any("reduced copy" in n for p in within["paths"] for n in p["diagnostics"]["notes"])


def test_fit_budget_setting_reaches_the_fit_and_the_answer_says_it_stopped():
    """In process (threads, ASGI): KCURVE_FIT_BUDGET bounds the refinement; the answer flags it
    and each path says whether its tolerance holds."""
    stopped, finished = _budget_runs("mode=outline&tolerance=0.1", "fit_budget")
    assert stopped["fit_stopped"] and any(p["diagnostics"]["fit_stopped"] for p in stopped["paths"])
    for p in stopped["paths"]:
        d = p["diagnostics"]
        assert d["within_tolerance"] == (d["max_error"] <= 0.1) or not d["fit_stopped"]
        assert d["fit_stopped"] == (not d["within_tolerance"])  # only paths beyond tolerance stop
    assert not finished["fit_stopped"] and all(p["diagnostics"]["within_tolerance"] for p in finished["paths"])
    assert finished["segments"] > stopped["segments"]
