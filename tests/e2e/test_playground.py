"""The playground page in headless Chromium (Debian's, driven by Playwright; nothing downloaded)."""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.e2e, pytest.mark.live]

ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = Path(os.environ.get("KCURVE_ARTIFACTS", ROOT / "build" / "e2e"))


def chromium() -> str:
    path = os.environ.get("KCURVE_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
    if not path:
        pytest.fail("Debian chromium not found (make e2e installs it as root; or set KCURVE_CHROMIUM)")
    return path


@pytest.fixture(scope="module")
def page(server):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium(), args=["--no-sandbox", "--disable-gpu"])
        pg = browser.new_page(viewport={"width": 1280, "height": 800})
        errors: list[str] = []
        pg.on("pageerror", lambda exc: errors.append(str(exc)))
        pg.goto(server + "/")
        yield pg
        assert errors == [], errors
        browser.close()


def settle(page) -> None:
    """Wait until the page has no request in flight and its last answer is for its points."""
    page.wait_for_function("window.kcurvePlayground.settled()")


def curve_d(page) -> str:
    return page.get_attribute("#curve", "d") or ""


def test_add_points_drag_and_vectorize_a_sketch(page, shared_dir):
    box = page.locator("#canvas").bounding_box()
    assert box is not None
    # five clicks make an open curve through five points
    spots = [(0.2, 0.6), (0.35, 0.3), (0.5, 0.55), (0.65, 0.3), (0.8, 0.6)]
    for fx, fy in spots:
        page.mouse.click(box["x"] + fx * box["width"], box["y"] + fy * box["height"])
    page.wait_for_function("document.querySelectorAll('#points circle').length === 5")
    settle(page)
    page.wait_for_function("document.getElementById('curve').getAttribute('d').startsWith('M ')")
    page.wait_for_function("document.getElementById('diag').textContent.includes('status: converged')")
    before = curve_d(page)
    assert before.count("Q") == 3  # an open κ-curve through 5 points: one quadratic per interior point
    assert page.locator("#comb line").count() > 20
    assert page.locator("#peaks circle").count() >= 3

    # drag the middle point: the curve follows (warm-started solves while the mouse moves)
    dot = page.locator("#points circle[data-index='2']").bounding_box()
    assert dot is not None
    x, y = dot["x"] + dot["width"] / 2, dot["y"] + dot["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 40, y + 60, steps=8)
    page.mouse.up()
    settle(page)
    page.wait_for_function("(d) => document.getElementById('curve').getAttribute('d') !== d", arg=before)
    page.wait_for_function("document.getElementById('diag').textContent.includes('status: converged')")
    assert "warm start: used" in page.text_content("#diag")
    assert "/v1/curves" in page.input_value("#curl")

    # another family, same points
    page.select_option("#family", "epsilon")
    page.wait_for_function("document.getElementById('curve').getAttribute('d').includes('C ')")
    page.wait_for_function("document.getElementById('diag').textContent.includes('status: converged')")

    # a sketch: the vectorized paths and their salient points appear over it
    page.set_input_files("#file", str(shared_dir / "raster-samples" / "sk_horse.png"))
    page.wait_for_function("document.querySelectorAll('#sketch-paths path').length > 0", timeout=60_000)
    assert page.locator("#sketch-points .corner").count() > 0
    assert "paths" in page.text_content("#vdiag")
    assert "/v1/vectorize" in page.input_value("#curl")
    assert "(dark ink" in page.text_content("#vdiag")
    # a changed option vectorizes it again: read as light ink, the white ground is the shape
    page.select_option("#v-ink", "light")
    page.wait_for_function("document.getElementById('vdiag').textContent.includes('(light ink')", timeout=60_000)
    assert "ink=light" in page.input_value("#curl")
    # options changed in quick succession: the last one's answer is what shows even when an
    # earlier one's arrives after it (here the light request is held back 1.5 s)
    def late(route):  # type: ignore[no-untyped-def]
        time.sleep(1.5)
        route.continue_()

    page.route("**/v1/vectorize?*ink=light*", late)
    with page.expect_response(lambda r: "ink=light" in r.url, timeout=60_000), \
            page.expect_response(lambda r: "ink=dark" in r.url, timeout=60_000):  # fmt: skip
        page.select_option("#v-ink", "light")
        page.select_option("#v-ink", "dark")
    page.unroute("**/v1/vectorize?*ink=light*")
    page.wait_for_function("document.getElementById('vdiag').textContent.includes('(dark ink')", timeout=60_000)
    page.wait_for_timeout(1000)  # the light answer, arrived last, has been read and dropped
    assert "(dark ink" in page.text_content("#vdiag")
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    shot = ARTIFACTS / "playground.png"
    page.screenshot(path=str(shot), full_page=True)
    assert shot.stat().st_size > 10_000


def test_page_and_assets_are_served_without_the_network(client):
    html = client.get("/")
    assert html.status_code == 200 and html.headers["content-type"].startswith("text/html")
    assert "/static/app.js" in html.text
    js = client.get("/static/app.js")
    assert js.status_code == 200 and "/v1/curves" in js.text
    assert "http://" not in js.text.replace(
        "http://www.w3.org/2000/svg", ""
    )  # nothing fetched from elsewhere


def test_closed_corner_per_point_option_and_delete(page):
    page.click("#clear")
    page.click("#v-clear")
    box = page.locator("#canvas").bounding_box()
    assert box is not None
    for fx, fy in [(0.3, 0.3), (0.7, 0.3), (0.75, 0.7), (0.3, 0.75)]:
        page.mouse.click(box["x"] + fx * box["width"], box["y"] + fy * box["height"])
    page.check("#closed")
    settle(page)
    page.wait_for_function("document.getElementById('curve').getAttribute('d').endsWith('Z')")
    page.wait_for_function("document.getElementById('diag').textContent.includes('status: converged')")
    # point 1 becomes a corner: the request carries the flag, the curve restarts there
    page.locator("#points circle[data-index='1']").click()
    page.check("#opt-corner")
    page.wait_for_function("document.querySelector('#points circle.corner') !== null")
    page.wait_for_function("document.getElementById('curl').value.includes('\"corners\"')")
    page.wait_for_function("document.getElementById('diag').textContent.includes('status: converged')")
    # εκ with a per-point a: the request carries the array
    page.select_option("#family", "epsilon")
    page.locator("#points circle[data-index='2']").click()
    page.fill("#opt-a", "0.9")
    page.press("#opt-a", "Enter")
    page.wait_for_function("document.getElementById('curl').value.includes('\"a\"')")
    page.wait_for_function("document.getElementById('diag').textContent.includes('status: converged')")
    # delete the selected point with the key
    page.locator("#canvas").focus()
    page.keyboard.press("Delete")
    page.wait_for_function("document.querySelectorAll('#points circle').length === 3")
    page.wait_for_function("document.getElementById('diag').textContent.includes('status: converged')")
