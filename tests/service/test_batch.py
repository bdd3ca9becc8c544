"""POST /v1/batch (NDJSON in and out) and the batch command line tool."""

from __future__ import annotations

import asyncio
import base64
import json
import time
from pathlib import Path

import httpx
import pytest

from service import batch as cli
from tests.raster import images
from tests.service.batch_work import crash_or_hang
from tests.service.live import start_server, stop_server
from tests.service.test_curves import assert_problem

pytestmark = pytest.mark.live

STAR = images.png(images.filled_star(200, centre=(100.0, 100.0), outer=80.0, inner=35.0)[0])
NDJSON = {"content-type": "application/x-ndjson"}


def post_batch(client: httpx.Client, lines: list[str]) -> list[dict]:
    resp = client.post("/v1/batch", content="\n".join(lines), headers=NDJSON)
    assert resp.status_code == 200 and resp.headers["content-type"].startswith("application/x-ndjson")
    return [json.loads(ln) for ln in resp.text.splitlines()]


def test_batch_answers_one_line_per_item_with_its_id(client):
    lines = [
        json.dumps({"id": "fit", "curves": {"points": [[0, 0], [1, 1], [2, 0]]}}),
        "{not json",
        json.dumps({"id": 7, "curves": {"points": [[0, 0]]}}),
        json.dumps(
            {
                "id": "sketch",
                "vectorize": {"image": base64.b64encode(STAR).decode(), "options": {"mode": "outline"}},
            }
        ),  # fmt: skip
        json.dumps({"id": "bad-image", "vectorize": {"image": base64.b64encode(b"nope").decode()}}),
        json.dumps({"id": "both", "curves": {}, "vectorize": {}}),
    ]
    out = {str(d["id"]) if d["id"] is not None else f"line{d['line']}": d for d in post_batch(client, lines)}
    assert set(out) == {"fit", "line1", "7", "sketch", "bad-image", "both"}
    assert out["fit"]["result"]["diagnostics"]["converged"]
    assert out["line1"]["problem"]["status"] == 400 and out["line1"]["problem"]["type"].endswith(
        "/malformed-json"
    )
    assert out["7"]["problem"]["status"] == 422
    corners = [p for p in out["sketch"]["result"]["paths"][0]["points"] if p["kind"] == "corner"]
    assert len(corners) == 10
    assert out["bad-image"]["problem"]["status"] == 415
    assert out["both"]["problem"]["status"] == 422


def test_batch_limits_and_media_type():
    proc, url = start_server({"KCURVE_MAX_BATCH_ITEMS": "3"})
    try:
        with httpx.Client(base_url=url, timeout=60) as c:
            item = json.dumps({"id": 1, "curves": {"points": [[0, 0], [1, 1]]}})
            body = assert_problem(c.post("/v1/batch", content="\n".join([item] * 4), headers=NDJSON),
                                  413, "limit-exceeded")  # fmt: skip
            assert body["limit"] == 3 and body["actual"] == 4
            assert len(post_batch(c, [item] * 3)) == 3
            assert_problem(c.post("/v1/batch", json={"id": 1}), 415, "unsupported-media-type")
    finally:
        stop_server(proc)


def make_inputs(folder: Path) -> None:
    (folder / "sub").mkdir(parents=True)
    (folder / "star.png").write_bytes(STAR)
    (folder / "sub" / "curve.json").write_text(json.dumps({"points": [[0, 0], [1, 1], [2, 0], [3, 1]]}))
    (folder / "broken.png").write_bytes(STAR[:200])
    (folder / "notes.json").write_text(json.dumps({"not": "an input"}))


def test_cli_converts_a_folder_resumably_and_reports_deterministic_failures(tmp_path, capsys):
    src, out = tmp_path / "in", tmp_path / "out"
    make_inputs(src)
    assert cli.main([str(src), str(out), "--jobs", "2", "--mode", "outline"]) == cli.EXIT_DETERMINISTIC
    svgs = sorted(p.relative_to(out).as_posix() for p in out.rglob("*.svg"))
    assert len(svgs) == 2 and svgs[0].startswith("star.") and svgs[1].startswith("sub/curve.")
    star_json = json.loads(next(out.glob("star.*.json")).read_text())
    assert sum(p["kind"] == "corner" for p in star_json["paths"][0]["points"]) == 10
    assert next(out.glob("star.*.svg")).read_text().startswith("<svg")
    failures = json.loads((out / "failures.json").read_text())
    assert [Path(f["input"]).name for f in failures] == ["broken.png"] and failures[0]["status"] == 422
    err = capsys.readouterr().err
    assert "converted 2, skipped 0, failed 1" in err
    # resumable: a rerun converts nothing new; other options make new outputs
    stamp = {p: p.stat().st_mtime_ns for p in out.rglob("*.svg")}
    assert cli.main([str(src), str(out), "--mode", "outline"]) == cli.EXIT_DETERMINISTIC
    assert "converted 0, skipped 2, failed 1" in capsys.readouterr().err
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*.svg") if p in stamp} == stamp
    # --force converts them again, in place (the same keys: no new files)
    assert cli.main([str(src), str(out), "--mode", "outline", "--force"]) == cli.EXIT_DETERMINISTIC
    assert "converted 2, skipped 0, failed 1" in capsys.readouterr().err
    redone = {p: p.stat().st_mtime_ns for p in out.rglob("*.svg")}
    assert redone.keys() == stamp.keys() and all(redone[p] > stamp[p] for p in stamp)
    again = json.loads(next(out.glob("star.*.json")).read_text())
    assert {k: v for k, v in again.items() if k != "timings"} == {k: v for k, v in star_json.items() if k != "timings"}
    assert cli.main([str(src), str(out), "--mode", "outline", "--tolerance", "2"]) == cli.EXIT_DETERMINISTIC
    assert len(list(out.glob("star.*.svg"))) == 2
    # --simplify is an option of its own (new outputs); without it the keys stay as they were
    before = set(out.glob("star.*.json"))
    assert cli.main([str(src), str(out), "--mode", "outline", "--simplify"]) == cli.EXIT_DETERMINISTIC
    (new,) = set(out.glob("star.*.json")) - before
    simplified = json.loads(new.read_text())
    assert simplified["segments"] <= star_json["segments"]
    assert sum(p["kind"] == "corner" for p in simplified["paths"][0]["points"]) == 10


def test_cli_shards_split_the_inputs_and_the_url_mode_uses_a_server(tmp_path, server, capsys):
    src = tmp_path / "in"
    make_inputs(src)
    (src / "broken.png").unlink()
    a = [j.source.name for j in cli.plan(src, tmp_path / "o", {}, 0, 2)]
    b = [j.source.name for j in cli.plan(src, tmp_path / "o", {}, 1, 2)]
    assert sorted(a + b) == ["curve.json", "star.png"] and not set(a) & set(b)
    out = tmp_path / "remote"
    assert cli.main([str(src), str(out), "--url", server, "--jobs", "2"]) == cli.EXIT_OK
    assert len(list(out.rglob("*.svg"))) == 2 and json.loads((out / "failures.json").read_text()) == []


def test_an_image_beyond_the_path_limit_fails_as_the_api_answers_it(tmp_path):
    """The batch tool's outcome for an image of more traced paths than KCURVE_MAX_PATHS is
    the API's 413 (a 1-px checkerboard with specks kept: a hole per white cell)."""
    import numpy as np

    yy, xx = np.mgrid[0:100, 0:100]
    src = tmp_path / "board.png"
    src.write_bytes(images.png(np.where((yy + xx) % 2 == 0, 0, 255).astype(np.uint8)))
    job = cli.Job(src, tmp_path / "board.svg", tmp_path / "board.json", "vectorize")
    outcome = cli.run_local(job, {"mode": "outline", "speckle": 0})
    assert not outcome.ok and outcome.status == 413 and "the limit is 2000" in outcome.detail
    assert not job.svg.exists()


def test_a_local_input_gets_time_budgets_from_the_timeout_and_its_json_says_where_they_stopped(tmp_path):
    """With ``--timeout`` the local pool's vectorize stops its fit at FIT_SHARE of it and
    writes the result, flagged, instead of running into the timeout; without it, no budget."""
    src = tmp_path / "ring.png"
    src.write_bytes(images.png(images.ring(200, (100, 100), 60, 8)))
    options = {"mode": "outline", "tolerance": 0.1}
    outs = {}
    for name, budget in (("free", None), ("tight", 1e-9)):
        job = cli.Job(src, tmp_path / f"{name}.svg", tmp_path / f"{name}.json", "vectorize")
        assert cli.run_local(job, options, budget=budget).ok
        outs[name] = json.loads(job.json.read_text())
    assert outs["tight"]["fit_stopped"] and not outs["free"]["fit_stopped"]
    assert all(p["diagnostics"]["within_tolerance"] for p in outs["free"]["paths"])
    assert outs["tight"]["segments"] < outs["free"]["segments"]
    assert cli.FIT_SHARE < 1.0 and cli.SIMPLIFY_SHARE <= cli.FIT_SHARE


def test_the_local_pool_loses_only_the_input_whose_worker_died_or_ran_past_its_timeout(tmp_path):
    """A worker killed mid-input (here it exits) and an input past ``timeout`` cost only
    themselves: the other inputs convert, the outcomes say what happened, at once."""
    src = tmp_path / "in"
    make_inputs(src)
    (src / "broken.png").unlink()
    for name in ("crash", "hang"):
        (src / f"{name}.png").write_bytes(STAR)
    jobs = cli.plan(src, tmp_path / "out", {"mode": "outline"}, 0, 1)
    seen: list[cli.Outcome] = []
    started = time.monotonic()
    outcomes = asyncio.run(
        cli.convert_local(jobs, {"mode": "outline"}, 2, 5.0, seen.append, work=crash_or_hang)
    )
    assert time.monotonic() - started < 90  # the hanging input runs for 120 s
    assert seen == outcomes and len(outcomes) == 4
    by_name = {o.job.source.stem: o for o in outcomes}
    assert by_name["star"].ok and by_name["curve"].ok
    assert by_name["star"].job.svg.read_text().startswith("<svg") and by_name["curve"].job.json.exists()
    crash, hang = by_name["crash"], by_name["hang"]
    assert not crash.ok and crash.status == 0 and "died" in crash.detail
    assert not hang.ok and hang.status == 504 and "took longer than 5 s" in hang.detail
    assert not crash.job.svg.exists() and not hang.job.svg.exists()


def test_cli_timeout_fails_a_slow_input_worth_a_retry_and_converts_the_rest(tmp_path, capsys):
    """A 600 × 600 blob field at ``--timeout 0.25`` is stopped and reported (504: exit status
    1, retry), the star (~10 ms) converts.

    The fit's and simplify's budgets are shares of ``--timeout`` (``FIT_SHARE``,
    ``SIMPLIFY_SHARE``): past them no point is inserted or tried, so only work they do not
    bound can run into the timeout. Here that is the first fits of the field's ~690 paths,
    ~1 s on this machine in a fast phase (4× the timeout; with no budget its simplify takes
    minutes). The test had drawn a 400 × 400 field at ``--timeout 1``: with the budgets it
    took 0.6–0.75 s in session 31 and converted.
    """
    import cv2
    import numpy as np

    src, out = tmp_path / "in", tmp_path / "out"
    src.mkdir()
    field = cv2.GaussianBlur(np.random.default_rng(3).random((600, 600)), (0, 0), 2.0)
    (src / "blobs.png").write_bytes(images.png(np.where(field < np.median(field), 0, 255).astype(np.uint8)))
    (src / "star.png").write_bytes(STAR)
    argv = [str(src), str(out), "--jobs", "2", "--mode", "outline", "--simplify", "--timeout", "0.25"]
    assert cli.main(argv) == cli.EXIT_RETRY
    (failure,) = json.loads((out / "failures.json").read_text())
    assert Path(failure["input"]).name == "blobs.png" and failure["status"] == 504
    assert "converted 1, skipped 0, failed 1" in capsys.readouterr().err
    assert len(list(out.glob("star.*.svg"))) == 1 and not list(out.glob("blobs.*"))


def test_cli_url_mode_retries_503_answers_after_retry_after(tmp_path, capsys):
    """A service that admits one vectorize at a time, with no queue, answers the others 503
    with Retry-After; the tool waits and retries (up to RETRIES times): every input converts."""
    src, out = tmp_path / "in", tmp_path / "out"
    src.mkdir()
    for i in range(4):
        (src / f"star{i}.png").write_bytes(STAR)
    proc, url = start_server(
        {"KCURVE_MAX_CONCURRENCY": "1", "KCURVE_MAX_QUEUE": "0", "KCURVE_RETRY_AFTER": "1"}
    )
    try:
        assert cli.main([str(src), str(out), "--url", url, "--jobs", "4", "--mode", "outline"]) == cli.EXIT_OK
        rejected = httpx.get(url + "/metrics").text
    finally:
        stop_server(proc)
    assert len(list(out.glob("star*.svg"))) == 4
    err = capsys.readouterr().err
    assert "converted 4, skipped 0, failed 0 (requests retried after a 503" in err
    assert 'status="503"' in rejected


def test_light_ink_is_an_option_of_the_outputs_key_only_when_asked(tmp_path):
    import argparse

    args = argparse.Namespace(
        mode="outline", detector="classical", tolerance=1.0, family="kappa", simplify=False,
        width_tolerance=cli.WIDTH_TOLERANCE, flatten=False,
    )
    assert "ink" not in cli.options_of(argparse.Namespace(**vars(args), ink="dark"))
    options = cli.options_of(argparse.Namespace(**vars(args), ink="light"))
    assert options["ink"] == "light"
    src = tmp_path / "negative.png"
    star, _ = images.filled_star(200, centre=(100.0, 100.0), outer=80.0, inner=35.0)
    src.write_bytes(images.png(255 - star))
    job = cli.Job(src, tmp_path / "n.svg", tmp_path / "n.json", "vectorize")
    assert cli.run_local(job, options).ok
    result = json.loads(job.json.read_text())
    assert result["image"]["ink"] == "light" and [p["hole"] for p in result["paths"]] == [False]
    assert sum(p["kind"] == "corner" for p in result["paths"][0]["points"]) == 10


def test_flatten_is_an_option_of_the_outputs_key_only_when_asked(tmp_path):
    """``--flatten`` reaches the vectorize (an unevenly lit page's glyphs, not its dark side) and
    the outputs' key; without it the keys of outputs made before the option stay as they were."""
    import argparse

    from solver.raster.pipeline import VectorizeOptions, vectorize

    args = argparse.Namespace(mode="outline", detector="classical", tolerance=1.0, family="kappa", simplify=False,
                              ink="dark", width_tolerance=cli.WIDTH_TOLERANCE)  # fmt: skip
    assert "flatten" not in cli.options_of(argparse.Namespace(**vars(args), flatten=False))
    options = cli.options_of(argparse.Namespace(**vars(args), flatten=True))
    assert options["flatten"] is True
    src = tmp_path / "page.png"
    even = images.small_text("kcurve traces the page", 0.8)
    src.write_bytes(images.png(images.unevenly_lit(even)))
    job = cli.Job(src, tmp_path / "p.svg", tmp_path / "p.json", "vectorize")
    assert cli.run_local(job, options).ok
    paths = json.loads(job.json.read_text())["paths"]
    assert len(paths) == len(vectorize(even, VectorizeOptions(mode="outline"))["paths"])


def test_width_tolerance_is_an_option_of_the_outputs_key_only_when_not_the_default(tmp_path):
    """``--width-tolerance`` defaults to the pipeline's own default (outputs made without it
    keep their keys); given, it reaches the fit: at 0 the glyphs' paths are fitted to the 1 px
    tolerance, by default to 0.2 × their 2.3–3.5 px widths."""
    import argparse

    from solver.raster.pipeline import VectorizeOptions

    assert cli.WIDTH_TOLERANCE == VectorizeOptions().width_tolerance
    args = argparse.Namespace(mode="outline", detector="classical", tolerance=1.0, family="kappa", simplify=False,
                              ink="dark", flatten=False)  # fmt: skip
    assert "width_tolerance" not in cli.options_of(argparse.Namespace(**vars(args), width_tolerance=0.2))
    src = tmp_path / "text.png"
    src.write_bytes(images.png(images.small_text()))
    fitted = {}
    for wt in (0.0, 0.2):
        options = cli.options_of(argparse.Namespace(**vars(args), width_tolerance=wt))
        assert ("width_tolerance" in options) == (wt == 0.0)
        job = cli.Job(src, tmp_path / f"t{wt}.svg", tmp_path / f"t{wt}.json", "vectorize")
        assert cli.run_local(job, options).ok
        fitted[wt] = {p["diagnostics"]["tolerance"] for p in json.loads(job.json.read_text())["paths"]}
    assert fitted[0.0] == {1.0}
    assert max(fitted[0.2]) < 1.0 and min(fitted[0.2]) < 0.5  # 0.2 × 2.3–3.5 px


def test_the_local_pool_feeds_many_inputs_a_few_at_a_time(tmp_path):
    """More inputs than calls kept in flight (2 per worker): each is converted once."""
    src = tmp_path / "in"
    src.mkdir()
    for i in range(7):
        (src / f"c{i}.json").write_text(json.dumps({"points": [[0, 0], [1, 1 + i], [2, 0], [3, 1]]}))
    jobs = cli.plan(src, tmp_path / "out", {}, 0, 1)
    seen: list[str] = []
    outcomes = asyncio.run(cli.convert_local(jobs, {}, 1, 60.0, lambda o: seen.append(o.job.source.name),
                                             work=crash_or_hang, initializer=None))  # fmt: skip
    assert sorted(seen) == [f"c{i}.json" for i in range(7)] and all(o.ok for o in outcomes)
    assert len(list((tmp_path / "out").glob("c*.json"))) == 7


def test_url_mode_retries_a_failed_connection_with_growing_waits(tmp_path, monkeypatch):
    from tests.service.live import free_port

    waits: list[float] = []
    monkeypatch.setattr(cli.time, "sleep", waits.append)
    src = tmp_path / "curve.json"
    src.write_text(json.dumps({"points": [[0, 0], [1, 1], [2, 0]]}))
    job = cli.Job(src, tmp_path / "c.svg", tmp_path / "c.json", "curves")
    outcome = cli.run_remote(job, {}, f"http://127.0.0.1:{free_port()}", timeout=5)  # nothing listens
    assert not outcome.ok and outcome.status == 0 and outcome.retries == cli.RETRIES
    assert waits == [0.5, 1.0, 2.0, 4.0] and not job.svg.exists()
