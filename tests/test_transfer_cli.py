"""``texsynth transfer`` and guided synthesis: the guide's size, following the guide, bad input."""
from __future__ import annotations

import os

import cv2
import numpy as np
import pytest

import synth
from synth.methods.graphcut.guidance import graphcut_transfer, guided_graphcut
from synth.metrics import luminance

from conftest import SAMPLE, assert_clean_error, texsynth

STYLE = SAMPLE
BLOCK = 12


def guide_image(h=96, w=120):
    """A disc and a bar on black, softened: large shapes a transfer must reproduce."""
    g = np.zeros((h, w), np.uint8)
    cv2.circle(g, (w // 3, h // 2), h // 3, 255, -1)
    cv2.rectangle(g, (w * 2 // 3, h // 6), (w * 2 // 3 + w // 8, h * 5 // 6), 160, -1)
    return cv2.GaussianBlur(g, (0, 0), 1.5)


def corr(a, b):
    return float(np.corrcoef(np.ravel(a), np.ravel(b))[0, 1])


def null_bound(h, w, block=BLOCK):
    """Five standard deviations of the correlation under independence.

    An output that ignored the guide would have a correlation with it of mean 0
    and standard deviation 1/sqrt(N), N the number of independent samples; the
    luminance inside one block comes from one exemplar block, so N is about the
    number of blocks, (h / step) (w / step) with step = block - overlap.
    """
    step = block - max(1, block // 6)
    n = (h / step) * (w / step)
    return 5.0 / np.sqrt(n)


@pytest.fixture
def files(tmp_path):
    cv2.imwrite(str(tmp_path / "guide.png"), guide_image())
    cv2.imwrite(str(tmp_path / "style.png"), cv2.imread(str(STYLE)))
    return tmp_path


@pytest.mark.parametrize("method", ["quilting", "graphcut"])
def test_transfer_has_the_guide_size_and_follows_it(files, method):
    p = texsynth("transfer", "style.png", "--guide", "guide.png", "--method", method, "--alpha", "0.2",
                 "--block", BLOCK, "-q", "-o", "out.png", cwd=files)
    assert p.returncode == 0, p.stderr
    out = cv2.imread(str(files / "out.png"), cv2.IMREAD_UNCHANGED)
    g = guide_image()
    assert out.shape == g.shape + (3,) and out.dtype == np.uint8
    r = corr(luminance(out[..., ::-1]), g)
    bound = null_bound(*g.shape)
    assert r > bound, (r, bound)
    # The bound separates: plain synthesis, which ignores the guide, stays below it.
    style = cv2.imread(str(STYLE))[..., ::-1].astype(np.float32) / 255
    plain = synth.quilt(style, g.shape, block=BLOCK, seed=0)
    assert abs(corr(luminance(plain.image), g)) < bound


def test_lower_alpha_follows_the_guide_more():
    style = cv2.imread(str(STYLE))[..., ::-1].astype(np.float32) / 255
    g = guide_image().astype(np.float32) / 255
    for run in (lambda a: synth.transfer(style, g, alpha=a, block=BLOCK, seed=0),
                lambda a: graphcut_transfer(style, g, alpha=a, patch=BLOCK, seed=0)):
        close, loose = run(0.1), run(0.9)
        assert close.image.shape[:2] == g.shape
        assert corr(luminance(close.image), g) > corr(luminance(loose.image), g)
        # Every pixel is still a copy of the style.
        s = close.source
        np.testing.assert_array_equal(close.image, style[s[..., 0], s[..., 1]])


def test_a_target_whose_remapped_tones_leave_the_unit_range_is_transferred():
    # A target of wide contrast remapped to a style's low-contrast statistics leaves [0, 1]; graph
    # cut refused it as a bad --guide-target (quilting never did). Clipped, it is transferred.
    from synth.methods.graphcut.guidance import match_statistics

    style = np.random.default_rng(0).random((48, 48, 3), dtype=np.float32)
    target = np.full((40, 40), 0.5, np.float32)
    target[:2, :5], target[-2:, -5:] = 0.0, 1.0  # rare extremes: the remap takes them far out
    lt = match_statistics(target[..., None], luminance(style)[..., None])
    assert lt.min() < 0 and lt.max() > 1
    res = graphcut_transfer(style, target, patch=8, seed=0)
    assert res.image.shape == (40, 40, 3)


def test_guided_graphcut_puts_labels_where_the_target_asks():
    # Exemplar: left half one texture, right half another; the label map says which.
    rng = np.random.default_rng(0)
    ex = np.zeros((48, 48, 3), np.float32)
    ex[:, :24] = rng.random((48, 24, 3)) * 0.3
    ex[:, 24:] = 0.7 + rng.random((48, 24, 3)) * 0.3
    labels = np.zeros((48, 48), np.float32)
    labels[:, 24:] = 1
    target = np.zeros((64, 80), np.float32)
    target[16:48, 20:60] = 1
    r = guided_graphcut(ex, labels, target, alpha=0.3, patch=8, seed=0)
    carried = synth.apply_provenance(r, labels)
    # Patches of 8 follow the label edges to within a patch: most pixels agree.
    assert (carried == target).mean() > 0.9
    assert r.diagnostics["guide_error"] == pytest.approx(float(((carried - target) ** 2).mean()))
    with pytest.raises(ValueError, match="must match"):
        guided_graphcut(ex, labels[:40], target)
    with pytest.raises(ValueError, match="random"):
        guided_graphcut(ex, labels, target, placement="random")


@pytest.mark.parametrize("method", ["quilting", "graphcut"])
def test_a_block_larger_than_the_style_is_clamped_with_one_warning(files, method):
    # The one rule (issue 13): valid but larger than the data allows -> clamp, one warning line.
    p = texsynth("transfer", "style.png", "--guide", "guide.png", "--method", method, "--block", "500",
                 "-o", "out.png", cwd=files)
    assert p.returncode == 0, p.stderr
    clamps = [ln for ln in p.stderr.splitlines() if "is larger than" in ln]
    assert len(clamps) == 1 and clamps[0].startswith("texsynth: warning: --block 500 is larger than"), p.stderr
    assert (files / "out.png").exists()


@pytest.mark.parametrize("args,needle", [
    (["transfer", "style.png", "--guide", "guide.png", "--alpha", "1.5"], "--alpha"),
    (["transfer", "style.png", "--guide", "missing.png"], "no such file"),
    (["transfer", "style.png", "--guide", "guide.png", "--block", "1"], "--block"),
    (["transfer", "style.png", "--guide", "guide.png", "--method", "graphcut", "--alpha", "-1"], "--alpha"),
    (["transfer", "style.png", "--guide", "guide.png", "--method", "graphcut", "--iterations", "2"],
     "does not apply"),
    (["transfer", "style.png", "--guide", "style.png", "-o", "style.png"], "input file"),
    (["transfer", "style.png"], "--guide"),
    (["synth", "style.png", "--guide-exemplar", "small.png", "--guide-target", "guide.png"], "must match"),
    (["synth", "style.png", "--guide-exemplar", "style.png"], "both"),
    (["synth", "style.png", "--guide-exemplar", "style.png", "--guide-target", "guide.png", "--size", "8x8"],
     "disagrees"),
    (["synth", "style.png", "--guide-exemplar", "style.png", "--guide-target", "guide.png",
      "--method", "quilting"], "graphcut"),
])
def test_bad_guides_are_one_line_and_write_nothing(files, args, needle):
    cv2.imwrite(str(files / "small.png"), np.zeros((20, 20), np.uint8))
    before = sorted(os.listdir(files))
    if "-o" not in args:
        args = [*args, "-o", "out.png"]
    p = texsynth(*args, cwd=files)
    assert_clean_error(p, needle)
    assert sorted(os.listdir(files)) == before


def test_16_bit_style_into_jpeg_is_refused(files):
    style = cv2.imread(str(files / "style.png")).astype(np.uint16) * 257
    cv2.imwrite(str(files / "style16.png"), style)
    before = sorted(os.listdir(files))
    p = texsynth("transfer", "style16.png", "--guide", "guide.png", "-o", "out.jpg", cwd=files)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "8 bits" in lines[0], p.stderr
    assert sorted(os.listdir(files)) == before


def test_transfer_options_come_from_the_specs():
    from texsynth.cli import build_parser
    from texsynth.clitools import UsageError
    from texsynth.commands.transfer import TRANSFER_SPECS
    from texsynth.spec_options import method_params

    parse = build_parser().parse_args
    args = parse(["transfer", "s.png", "--guide", "g.png", "-o", "o.png", "--method", "graphcut",
                  "--block", "10", "--no-match-luminance"])
    # --block is graph cut's patch; a switch on by default is offered as its negation.
    assert method_params(args, TRANSFER_SPECS, "graphcut") == {"patch": 10, "match_luminance": False}
    args = parse(["transfer", "s.png", "--guide", "g.png", "-o", "o.png", "--exemplar-tileable"])
    assert method_params(args, TRANSFER_SPECS, "quilting") == {"exemplar_tileable": True}
    with pytest.raises(UsageError, match="--exemplar-tileable does not apply to --method graphcut"):
        method_params(args, TRANSFER_SPECS, "graphcut")


def test_a_transfer_is_not_judged_by_the_exemplars_arrangement():
    # The guide sets a transfer's arrangement: grass onto the camera-man and the astronaut was
    # flagged structure (coarse patches, orientation histograms unlike the exemplar's halves).
    from skimage import data
    from skimage.transform import resize

    ex = data.grass()[:256, :256].astype(np.float32) / 255
    for guide, side in ((data.camera(), 192), (data.astronaut(), 160)):
        g = resize(guide.astype(np.float32) / 255, (side, side), anti_aliasing=True).astype(np.float32)
        r = synth.transfer(ex, g, seed=0)
        assert r.diagnostics["failure_scores"]["guided"] == 1
        assert not any(r.flags.values()), r.flags


def test_a_transfer_keeps_the_flags_a_guide_cannot_explain():
    from synth import detect as D

    guided = {"guided": 1, "exemplar_std": 0.2, "structure_content": 0.9, "structure_ratio": 3.0,
              "appearance_ratio": 5.0, "coarse_contrast": 1.0, "verbatim_share": 1.0, "verbatim_visible": 1.0}
    assert not any(D.flags_from_scores(guided).values())
    assert D.flags_from_scores({**guided, "guided": 0})["structure"]  # the same numbers of a synthesis
    assert D.flags_from_scores({**guided, "fine_contrast": 0.3})["structure"]  # blurred
    assert D.flags_from_scores({**guided, "seam_edges": 100, "seam_ratio": 3.0})["seams"]
    assert D.flags_from_scores({**guided, "garbage_ratio": 3.0})["garbage"]
    line, = D.warning_lines({"structure": True}, {"fine_contrast": 0.3}, method="graphcut-transfer")
    assert line.endswith("try --method quilting (it copies pixels unchanged)")


def _use_counts(result, shape):
    s = result.source.reshape(-1, 2)
    return np.bincount(s[:, 0] * shape[1] + s[:, 1], minlength=shape[0] * shape[1])


def test_a_flat_guide_takes_varied_blocks_with_the_reuse_cost():
    # A disc on a flat ground: without the reuse cost (the paper's rule) one block matches the flat
    # ground best everywhere and repeats on the block grid (half the output from blocks used ten
    # times as often as the average); with it the ground takes turns among many blocks.
    from texsynth.bundled import load_sample

    style = load_sample("gravel")
    yy, xx = np.mgrid[0:128, 0:128]
    guide = np.where((yy - 64) ** 2 + (xx - 64) ** 2 < 30 ** 2, 0.25, 0.6).astype(np.float32)
    for transfer, on in ((synth.transfer, 0.01), (graphcut_transfer, 1.0)):
        runs = {r: transfer(style, guide, seed=0, reuse=r, **{"block" if transfer is synth.transfer else "patch": 12})
                for r in (0.0, on)}
        hot, used, corr = {}, {}, {}
        for r, res in runs.items():
            uses = _use_counts(res, style.shape)
            hot[r] = uses[uses >= 10 * uses.sum() / (uses > 0).sum()].sum() / uses.sum()
            used[r] = (uses > 0).mean()
            corr[r] = np.corrcoef(luminance(res.image).ravel(), guide.ravel())[0, 1]
        # Quilting 0.51 -> 0, graph cut 0.22 -> 0 of the output from such blocks; the disc still
        # followed (correlation 0.65 -> 0.59, 0.56 -> 0.50).
        assert hot[0.0] > 0.15 and hot[on] < 0.05, (transfer, hot)
        assert used[on] > 1.5 * used[0.0], (transfer, used)
        assert corr[on] > corr[0.0] - 0.1 and corr[on] > 0.45, (transfer, corr)
    again = synth.transfer(style, guide, seed=0, block=12, reuse=0.01)
    assert np.array_equal(again.image, synth.transfer(style, guide, seed=0, block=12).image)


def test_in_size_resizes_the_style_first(files):
    # The peer's --in-size: the same bytes as the library's transfer from the resized style.
    from texcore.resample import resize
    from texsynth.io import read_image

    p = texsynth("transfer", "style.png", "--guide", "guide.png", "--in-size", "64", "--block", 8, "-q",
                 "-o", "out.png", cwd=files)
    assert p.returncode == 0, p.stderr
    style = read_image(files / "style.png")
    small = resize(style, 64 * style.shape[0] // max(style.shape[:2]), 64 * style.shape[1] // max(style.shape[:2]))
    want = synth.transfer(small, read_image(files / "guide.png"), block=8, seed=0).image
    assert np.array_equal(read_image(files / "out.png"), np.round(np.clip(want, 0, 1) * 255) / 255)
    assert_clean_error(texsynth("transfer", "style.png", "--guide", "guide.png", "--in-size", "0", "-o", "x.png",
                                cwd=files), "--in-size")
