"""texsynth report: a self-contained page whose every image is an embedded PNG that loads."""
from __future__ import annotations

import base64
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser

import cv2
import numpy as np
import pytest


from conftest import install_standins, make_fake_peer, sample

from texsynth.report import build_report, provenance_image, provenance_key, seam_image, tile2x2

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
          "--disable-background-networking", "--disable-component-update", "--disable-sync"]


class _Collect(HTMLParser):
    def __init__(self):
        super().__init__()
        self.imgs, self.attrs, self.tags = [], [], []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.tags.append((tag, attrs))
        self.attrs += [(tag, k, v or "") for k, v in attrs.items()]
        if tag == "img":
            self.imgs.append(attrs)


def _parse(page: str) -> _Collect:
    c = _Collect()
    c.feed(page)
    return c


def _decode_png(uri: str) -> np.ndarray:
    assert uri.startswith("data:image/png;base64,"), uri[:40]
    data = base64.b64decode(uri.split(",", 1)[1], validate=True)
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    assert img is not None and img.size > 0
    return img


def _exemplars():
    return {"pebbles": sample("pebbles")[:32, :32], "brick": sample("brick")[:32, :32]}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """One report (stand-in methods, fake peer) shared by the page tests: built once."""
    tmp = tmp_path_factory.mktemp("report")
    params = {"quilting": {"block": 8}, "graphcut": {"patch": 8}, "efros-leung": {"window": 5},
              "pixel-fast": {"window": 5}}
    with pytest.MonkeyPatch.context() as mp:
        install_standins(mp)
        return build_report(_exemplars(), size=(24, 28), seed=2, out_dir=tmp / "rep", params=params,
                            peer=make_fake_peer(tmp), render_size=32)


def test_page_is_self_contained(report):
    page = report.read_text(encoding="utf-8")
    c = _parse(page)
    for tag, key, value in c.attrs:
        assert not re.match(r"\s*(https?:)?//", value), (tag, key, value[:80])
    assert not re.search(r"url\(\s*['\"]?(https?:)?//|@import", page)
    assert not [t for t, a in c.tags if t == "script" and "src" in a]
    assert not [t for t, a in c.tags if t == "link"]
    # 2 exemplars x (exemplar, enlarged, key) + per method: side-by-side, output, tiled,
    # provenance, seams (+ 3-D views when render.scene works) + the chart.
    assert len(c.imgs) >= 2 * (3 + 4 * 5 + 2 + 1 + 1)
    for attrs in c.imgs:
        img = _decode_png(attrs["src"])
        assert attrs.get("alt")
        # Shown at a whole multiple of the true size, pixelated where enlarged.
        w, h = int(attrs["width"]) if "width" in attrs else img.shape[1], int(attrs.get("height", img.shape[0]))
        zoom = w // img.shape[1]
        assert w == zoom * img.shape[1] and h == zoom * img.shape[0]
        assert (zoom > 1) == ("px" in attrs.get("class", ""))
    assert "image-rendering: pixelated" in page


def test_page_content(report):
    page = report.read_text(encoding="utf-8")
    for text in ("pebbles", "brick", "Tiled 2×2", "Provenance", "Seams", "Metrics and times",
                 "Speed versus accuracy", "Pareto front", "texture-synthesis", "28×24",
                 "no failure flagged", "no garbage", "n/a: seams, verbatim, repetition", "seed 2"):
        assert text in page, text
    assert re.search(r'class="badge bad"[^>]*>seams<', page)  # the stand-in detector flags quilting
    out = report.parent
    assert (out / "speed_accuracy.png").exists() and (out / "speed_accuracy.svg").exists()
    assert (out / "report.json").exists()


def test_missing_renderer_is_noted(standins, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "render.scene", None)  # import fails
    index = build_report({"g": sample("gravel")[:24, :24]}, size=16, methods=["quilting"],
                         params={"quilting": {"block": 8}}, out_dir=tmp_path, peer=False)
    page = index.read_text()
    assert "3-D views omitted" in page and "On a sphere" not in page


def test_failed_method_is_shown_not_fatal(standins, tmp_path):
    index = build_report({"g": sample("gravel")[:24, :24]}, size=16, methods=["quilting", "graphcut"],
                         params={"quilting": {"fail": True}, "graphcut": {"patch": 8}}, out_dir=tmp_path,
                         peer=False)
    page = index.read_text()
    assert "stand-in asked to fail" in page and ">graphcut<" in page


def test_image_helpers():
    assert tile2x2(np.zeros((3, 5, 2))).shape == (6, 10, 2)
    src = np.dstack(np.mgrid[0:4, 0:6]).astype(np.int32)
    src[0, 0] = -1
    vis = provenance_image(src, (4, 6))
    assert vis.shape == (4, 6, 3) and vis[0, 0].tolist() == [0, 0, 1] and vis[3, 5].tolist() == [1, 1, 0]
    np.testing.assert_array_equal(provenance_key((4, 6))[1:, 1:], vis[1:, 1:])
    strength = np.zeros((4, 6), np.float32)
    strength[2, 3] = 0.5
    seams = seam_image(strength, np.full((4, 6), 0.5, np.float32), scale=0.5)
    assert seams.shape == (4, 6, 3) and seams[2, 3].max() > 0.8 and seams[0, 0].max() < 0.2


def test_build_report_rejects_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="at least one"):
        build_report({}, size=16, out_dir=tmp_path)
    with pytest.raises(ValueError, match="unknown method"):
        build_report({"g": sample("gravel")}, size=16, methods=["nope"], out_dir=tmp_path)


def test_cli_report_prints_the_page(standins, tmp_path, capsys):
    from texsynth.cli import main
    from texsynth.io import write_image

    ex = tmp_path / "grass.png"
    write_image(ex, sample("grass")[:32, :32])
    out = tmp_path / "r"
    assert main(["report", str(ex), "-o", str(out), "--size", "24x16", "--methods", "quilting",
                 "--no-peer", "-q"]) == 0
    assert capsys.readouterr().out.strip() == str(out / "index.html")
    assert (out / "index.html").exists()
    assert main(["report", str(ex), "-o", str(out), "--size", "big"]) == 2


def test_report_with_the_real_library(tmp_path):
    """Every landed method, metric, detector and renderer, at a tiny size."""
    params = {"quilting": {"block": 8}, "graphcut": {"patch": 8}, "efros-leung": {"window": 5},
              "pixel-fast": {"window": 5}}
    index = build_report({"pebbles": sample("pebbles")[:32, :32]}, size=24, params=params,
                         out_dir=tmp_path, peer=False, render_size=32)
    page = index.read_text()
    assert "Failed:" not in page, re.findall(r"Failed: [^<]*", page)
    for attrs in _parse(page).imgs:
        _decode_png(attrs["src"])


def _chromium(args, tmp_path, timeout=60):
    return subprocess.run([CHROMIUM, *_FLAGS, f"--user-data-dir={tmp_path / 'chromium-profile'}", *args],
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed")
def test_page_loads_in_headless_chromium(report, tmp_path):
    url = report.resolve().as_uri()
    dom = _chromium(["--virtual-time-budget=10000", "--dump-dom", url], tmp_path)
    assert dom.returncode == 0, dom.stderr[-2000:]
    m = re.search(r"<html[^>]*>", dom.stdout)
    assert m, dom.stdout[:500]
    root = m.group(0)
    total = int(re.search(r'data-images-total="(\d+)"', root).group(1))
    loaded = int(re.search(r'data-images-loaded="(\d+)"', root).group(1))
    assert total == len(_parse(report.read_text()).imgs) and loaded == total
    assert 'data-errors="0"' in root and 'data-check="ok"' in root

    shot = tmp_path / "shot.png"
    res = _chromium([f"--screenshot={shot}", "--window-size=1280,1600", "--hide-scrollbars", url], tmp_path)
    assert res.returncode == 0 and shot.exists(), res.stderr[-2000:]
    img = cv2.imread(str(shot), cv2.IMREAD_COLOR)
    assert img.shape[:2] == (1600, 1280)
    assert img.std() > 10  # something was drawn, not a blank page


def test_cli_report_interrupted_leaves_nothing_it_created(standins, tmp_path, monkeypatch, capsys):
    import texsynth.report
    from texsynth.cli import main
    from texsynth.io import write_image

    ex = tmp_path / "grass.png"
    write_image(ex, sample("grass")[:32, :32])

    def interrupt(*a, **k):  # the chart files are written, then Ctrl-C
        raise KeyboardInterrupt

    monkeypatch.setattr(texsynth.report, "write_json", interrupt)
    out = tmp_path / "a" / "r"
    argv = [str(ex), "--size", "24x16", "--methods", "quilting", "--no-peer", "-q"]
    assert main(["report", *argv, "-o", str(out)]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grass.png"]


# ---------------------------------------------------------------------------
# Sizes, time budgets and the tiling check (texsynth.plan)
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("shape", [(16, 16), (96, 96), (400, 400), (300, 520), (1024, 1024)])
def test_report_size_is_larger_than_the_exemplar(shape):
    from texsynth.plan import MAX_AUTO_SIDE, report_size

    h, w = report_size(shape)
    assert h > shape[0] and w > shape[1]  # a crop of the exemplar cannot be the answer
    assert h % 8 == 0 and w % 8 == 0
    for side, out in ((shape[0], h), (shape[1], w)):
        assert out == max(-(-2 * side // 8) * 8 if 2 * side <= MAX_AUTO_SIDE else MAX_AUTO_SIDE,
                          -(-5 * side // 32) * 8)


def test_exact_efros_leung_is_downscaled_or_skipped_to_fit_its_budget():
    from texsynth.plan import MIN_EL_EXEMPLAR, estimate_seconds, plan_run

    # The case: a 400 px photo took 102 s to 96x96.
    assert 102 / 2 <= estimate_seconds("efros-leung", (400, 400), (96, 96)) <= 2 * 102
    p = plan_run("efros-leung", (400, 400), (512, 512), budget_s=20)
    assert p.scale > 1 and not p.skipped and p.estimate_s <= 20
    assert p.size == (round(512 / p.scale), round(512 / p.scale))
    assert estimate_seconds("efros-leung", (400 // (p.scale - 1),) * 2, (512 // (p.scale - 1),) * 2) > 20
    assert "downscaled" in p.note and "budget" in p.note
    small = plan_run("efros-leung", (96, 96), (192, 192), budget_s=20)
    assert small.scale == 1 and small.note == ""
    skip = plan_run("efros-leung", (40, 40), (80, 80), budget_s=1e-4)
    assert skip.skipped and "skipped" in skip.note and 40 // 2 < MIN_EL_EXEMPLAR
    # The linear methods run at the size asked, with a note when over budget.
    fast = plan_run("graphcut", (400, 400), (512, 512), budget_s=20)
    assert fast.scale == 1 and fast.size == (512, 512) and not fast.skipped


def test_scoring_queries_bound_the_patch_searches():
    from texsynth.plan import SCORING_WORK, scoring_queries

    assert scoring_queries((96, 96), (192, 192)) == (32768, 512)  # the metrics' defaults
    coh, com = scoring_queries((400, 400), (512, 512))
    assert coh * 394 * 394 <= SCORING_WORK and coh >= 256 and com == 512


def test_report_on_a_photo_sized_exemplar_plans_and_checks_tiling(standins, tmp_path):
    import json

    ex = np.clip(cv2.resize(sample("gravel"), (160, 160)), 0, 1)
    index = build_report({"photo": ex}, out_dir=tmp_path, peer=False, render_size=32, budget_s=0.5,
                         params={"quilting": {"block": 16}, "graphcut": {"patch": 16}})
    doc = json.loads((tmp_path / "report.json").read_text())
    assert doc["meta"]["sizes"] == {"photo": [320, 320]} and doc["meta"]["budget_s"] == 0.5
    recs = {r["method"]: r for r in doc["records"]}
    el = recs["efros-leung"]
    assert el["plan"]["scale"] > 1 and (el["height"], el["width"]) == tuple(el["plan"]["size"])
    assert el["height"] < 320 and doc["meta"]["plans"]["photo"]["efros-leung"]["scale"] == el["plan"]["scale"]
    for m in ("pixel-fast", "quilting", "graphcut"):
        assert (recs[m]["height"], recs[m]["width"]) == (320, 320) and recs[m]["plan"]["scale"] == 1
    for r in recs.values():
        t = r["tiling"]
        assert isinstance(t["tiles"], bool) and set(t["checks"]) == {"u", "v", "cylinder_seam", "sphere_seam"}
        assert {"north", "south", "pinch"} <= set(t["poles"]) and t["reasons"]
    page = index.read_text()
    assert page.count("Tiling check") == len(recs)
    assert "u wrap (left/right)" in page and "sphere poles" in page
    assert "downscaled" in page and "320×320" in page and "0.5 s time budget" in page
    for attrs in _parse(page).imgs:
        _decode_png(attrs["src"])


def test_report_skips_exact_efros_leung_when_no_downscale_fits(standins, tmp_path):
    import json

    index = build_report({"g": sample("gravel")[:40, :40]}, methods=["efros-leung", "quilting"],
                         params={"quilting": {"block": 8}}, out_dir=tmp_path, peer=False, budget_s=1e-6)
    recs = {r["method"]: r for r in json.loads((tmp_path / "report.json").read_text())["records"]}
    assert recs["efros-leung"]["skipped"] and recs["efros-leung"]["time_s"] is None
    assert recs["quilting"]["time_s"] is not None  # linear methods still run, noted as over budget
    page = index.read_text()
    assert "skipped: time budget" in page and "use pixel-fast" in page


def test_tiling_check_agrees_with_mapping_tiling():
    from mapping.procedural import periodic_noise
    from mapping.tiling import tiling_scores, verdict
    from texsynth.report import tiling_check

    good = periodic_noise(48, period=4)
    ramp = np.tile(np.linspace(0, 1, 48, dtype=np.float32), (48, 1))
    for img, tiles in ((good, True), (ramp, False)):
        t = tiling_check(img)
        assert t["tiles"] is tiles and t["reasons"] == verdict(tiling_scores(img))[1]
    assert not tiling_check(ramp)["checks"]["u"]["ok"] and tiling_check(ramp)["checks"]["v"]["ok"]
    assert tiling_check(np.zeros((8, 8), np.float32))["tiles"] is None
