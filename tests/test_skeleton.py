"""The one method skeleton and the per-method specs (issue 13): every method validates,
records and returns the same way."""
from __future__ import annotations

import importlib
import inspect
import re
import sys
import warnings

import numpy as np
import pytest

import synth
from synth.spec import SPECS, Param
from texcore.params import ClampWarning, ParameterError

EX = np.random.default_rng(7).random((24, 24, 3)).astype(np.float32)
SMALL = {"efros-leung": {"window": 5}, "pixel-fast": {}, "quilting": {"block": 8},
         "graphcut": {"patch": 8, "refine": 0}}
COMMON_PARAMS = {"size", "seed", "tileable", "mask", "exemplar_mask"}


# The detectors are off in this module (tests/conftest.py); the tests of the flags turn them on.
pytestmark = pytest.mark.usefixtures("no_detector")


def run(method, ex=EX, size=(16, 20), **kw):
    return synth.synthesize(ex, size, method=method, seed=3, **{**SMALL[method], **kw})


@pytest.mark.parametrize("method", synth.METHODS)
def test_channel_axis_comes_back(method):
    chw = np.ascontiguousarray(np.moveaxis(EX, -1, 0))
    first = run(method, chw, channel_axis=0)
    last = run(method)
    assert first.image.shape == (3, 16, 20)
    np.testing.assert_array_equal(np.moveaxis(first.image, 0, -1), last.image)
    gray = run(method, EX[..., 0], channel_axis=None)
    assert gray.image.shape == (16, 20)


@pytest.mark.parametrize("method", synth.METHODS)
def test_same_params_keys_and_diagnostics_names(method):
    res = run(method)
    spec = SPECS[method]
    assert set(res.params) == COMMON_PARAMS | {p.name for p in spec.params}
    assert res.params["size"] == [16, 20] and res.params["seed"] == 3
    assert res.params["tileable"] is False and res.params["mask"] is False
    assert res.diagnostics["seam_cost_total"] == pytest.approx(float(res.seam_cost.sum()), rel=1e-6)
    assert res.diagnostics["clamped"] == {}
    assert "seam_cost" not in res.diagnostics  # one name: seam_cost_total
    assert res.method == method


def test_transfer_uses_the_skeleton_too():
    target = np.tile(np.linspace(0, 1, 20, dtype=np.float32), (16, 1))
    res = synth.transfer(EX, target, block=8, seed=1)
    assert res.method == "quilting-transfer" and res.image.shape == (16, 20, 3)
    assert {"size", "seed", "block", "alpha", "iterations"} <= set(res.params)
    assert "seam_cost_total" in res.diagnostics
    chw = np.moveaxis(EX, -1, 0)
    assert synth.transfer(chw, target, block=8, seed=1, channel_axis=0).image.shape == (3, 16, 20)


@pytest.mark.parametrize("method,name,big", [
    ("efros-leung", "window", 31), ("pixel-fast", "window", 31), ("quilting", "block", 40),
    ("graphcut", "patch", 40),
])
def test_one_rule_larger_than_the_exemplar_is_clamped_with_one_warning(method, name, big):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = run(method, **{name: big})
    clamps = [w for w in caught if w.category is ClampWarning]
    assert len(clamps) == 1 and clamps[0].message.name == name
    assert f"{name}={big} is larger than the 24x24 exemplar" in str(clamps[0].message)
    assert res.diagnostics["clamped"][name]["requested"] == big


@pytest.mark.parametrize("method,kw,name", [
    ("efros-leung", {"window": 6}, "window"), ("pixel-fast", {"window": 0}, "window"),
    ("pixel-fast", {"candidates": 0}, "candidates"), ("quilting", {"block": 1}, "block"),
    ("quilting", {"tolerance": float("nan")}, "tolerance"), ("graphcut", {"k": -1.0}, "k"),
    ("graphcut", {"placement": "best"}, "placement"), ("graphcut", {"overlap": 8}, "overlap"),
    ("quilting", {"overlap": 8}, "overlap"), ("graphcut", {"tileable": 1}, "tileable"),
    ("efros-leung", {"seed": -1}, "seed"),
])
def test_one_rule_out_of_range_and_inconsistent_pairs_are_errors(method, kw, name):
    kw = {"seed": 3, **kw}
    with pytest.raises(ParameterError) as info:
        synth.method_function(method)(EX, (16, 20), **{**SMALL[method], **kw})
    assert info.value.name == name


def test_unknown_parameters_are_a_type_error():
    with pytest.raises(TypeError):
        synth.pixel_fast(EX, 16, k=4)  # renamed: candidates


def test_the_skeleton_refuses_masks_a_spec_does_not_support():
    from synth._method import Output, run_method
    from synth.spec import MethodSpec

    spec = MethodSpec("copy", "a crop, for this test", (), tileable=False)

    def core(job):
        h, w = job.size
        src = np.stack(np.mgrid[0:h, 0:w], -1).astype(np.int32)
        return Output(job.exemplar[:h, :w], src, None, {}, {})

    common = dict(seed=0, tileable=False, channel_axis=-1, progress=False, allow_large=False, params={})
    assert run_method(spec, core, EX, (8, 8), **common).image.shape == (8, 8, 3)
    for name in ("mask", "exemplar_mask"):
        with pytest.raises(ParameterError, match="not supported by copy") as info:
            run_method(spec, core, EX, (8, 8), **common, **{name: np.zeros(EX.shape[:2], bool)})
        assert info.value.name == name
    with pytest.raises(ParameterError, match="not supported by copy"):
        run_method(spec, core, EX, (8, 8), **{**common, "tileable": True})


def test_exemplar_mask_is_never_copied_and_all_hidden_is_refused():
    hidden = np.zeros(EX.shape[:2], bool)
    hidden[:, :12] = True
    res = synth.efros_leung(EX, (14, 14), window=5, exemplar_mask=hidden, seed=2)
    assert not hidden[res.source[..., 0], res.source[..., 1]].any()
    assert res.params["exemplar_mask"] is True
    with pytest.raises(ParameterError, match="hides every exemplar pixel"):
        synth.efros_leung(EX, 8, window=5, exemplar_mask=np.ones(EX.shape[:2], bool))
    with pytest.raises(ParameterError, match="shape"):
        synth.efros_leung(EX, 8, window=5, exemplar_mask=np.ones((3, 3), bool))


def test_no_function_shadows_a_module():
    for name, module in (("graphcut", "synth.methods.graphcut.core"), ("efros_leung", "synth.methods.efros_leung.core"),
                         ("pixel_fast", "synth.methods.pixel_fast.core"), ("quilt", "synth.methods.quilting.core")):
        mod = importlib.import_module(module)
        assert getattr(mod, name) is getattr(synth, name)
        assert f"synth.{name}" not in sys.modules
    assert not hasattr(synth, "efros_leung_reference")


def test_specs_are_consistent_with_the_functions_and_the_cli():
    from synth.methods.graphcut.guidance import graphcut_transfer
    from synth.spec import GRAPHCUT_TRANSFER, TRANSFER
    from texsynth.commands.synth import method_specs
    from texsynth.commands.transfer import TRANSFER_SPECS
    from texsynth.spec_options import merged_options

    functions = [(spec, synth.method_function(method)) for method, spec in SPECS.items()]
    functions += [(TRANSFER, synth.transfer), (GRAPHCUT_TRANSFER, graphcut_transfer)]
    for spec, fn in functions:
        sig = inspect.signature(fn).parameters
        for p in spec.params:
            assert p.name in sig, (spec.name, p.name)
            assert sig[p.name].default == p.default, (spec.name, p.name)
    for specs in (method_specs(), TRANSFER_SPECS):
        for flag, uses in merged_options(specs).items():
            assert len({p.kind for _, p in uses}) == 1, flag


def test_help_shared_by_several_methods_is_said_once():
    from texsynth.commands.synth import method_specs
    from texsynth.spec_options import _option_help, merged_options

    for flag, uses in merged_options(method_specs()).items():
        text = _option_help(uses)
        for _, p in uses:
            assert text.count(p.help.replace("%", "%%")) == 1, (flag, text)
        assert all(m in text for m, _ in uses), flag


def _documented(fn) -> set:
    """Names in the numpydoc ``Parameters`` section of ``fn``'s docstring."""
    doc = inspect.getdoc(fn)
    section = doc.split("Parameters\n----------\n", 1)[1].split("\n\n", 1)[0] if doc else ""
    section = re.split(r"\n(?:Returns|Raises|Examples|Notes|References)\n-+\n", section)[0]
    names = set()
    for line in section.splitlines():
        m = re.match(r"^([A-Za-z_][\w, ]*) :", line)
        if m:
            names.update(n.strip() for n in m.group(1).split(","))
    return names


def test_every_spec_parameter_is_in_the_signature_and_the_docstring():
    from synth.spec import GRAPHCUT_TRANSFER, TRANSFER

    for spec in (*SPECS.values(), TRANSFER, GRAPHCUT_TRANSFER):
        fn = synth.method_function(spec.name) if spec.name in SPECS else getattr(
            importlib.import_module(spec.function.split(":")[0]), spec.function_name)
        documented = _documented(fn)
        missing = [p.name for p in spec.params if p.name not in documented]
        assert not missing, (spec.name, missing)
        assert spec.arguments({p.name: i for i, p in enumerate(spec.params)}) == {
            p.name: i for i, p in enumerate(spec.params)}


def test_a_new_graphcut_parameter_is_one_spec_line(monkeypatch):
    """CONTRIBUTING.md's example: one Param line gives the flag, its help with the default, the
    range check, the per-method refusal and the value handed to the method."""
    import dataclasses

    from synth.spec import GRAPHCUT
    from texsynth import cli
    from texsynth.clitools import UsageError
    from texsynth.commands.synth import method_specs
    from texsynth.spec_options import method_params

    knob = Param("seam_knob", "float", 0.5, "a knob for this test", low=0.0, metavar="X")
    monkeypatch.setitem(SPECS, "graphcut", dataclasses.replace(GRAPHCUT, params=GRAPHCUT.params + (knob,)))
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction").choices["synth"]
    helptext = " ".join(sub.format_help().split())
    assert "--seam-knob X" in helptext and "a knob for this test (default: 0.5)" in helptext
    args = parser.parse_args(["synth", "in.png", "-o", "out.png", "--seam-knob", "2.5"])
    assert method_params(args, method_specs(), "graphcut")["seam_knob"] == 2.5
    with pytest.raises(UsageError, match="--seam-knob does not apply to --method quilting"):
        method_params(args, method_specs(), "quilting")
    with pytest.raises(ParameterError, match="seam_knob must be >= 0.0"):
        SPECS["graphcut"].validate({"seam_knob": -1.0})


def test_sweep_comes_from_the_specs():
    from texsynth.sweep import default_settings

    quick = default_settings(quick=True)
    assert [s.method for s in quick] == list(synth.METHODS)
    assert [s.params for s in quick] == [dict(SPECS[m].quick[0]) for m in synth.METHODS]
    full = default_settings(["graphcut"])
    assert [s.params for s in full] == [dict(p) for p in SPECS["graphcut"].sweep]


def test_param_validation_examples():
    p = Param("jitter", "float", 0.1, "share", low=0.0, high=1.0)
    assert p.validate(0.5) == 0.5
    with pytest.raises(ParameterError, match=r"jitter must be in \[0.0, 1.0\]"):
        p.validate(1.5)
