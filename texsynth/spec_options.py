"""Command-line options derived from method specifications (:mod:`synth.spec`).

``texsynth synth`` and ``texsynth transfer`` offer the parameters of several
methods through one set of options: a flag shared by several methods (same
``Param.cli_flag``) is one option whose help lists every method's default, and
an option set for a method that lacks it is refused by name.
"""
from __future__ import annotations

from .clitools import UsageError


def merged_options(specs: dict) -> dict:
    """Flag -> [(method, Param), ...] over ``specs`` (method name -> MethodSpec), in their order."""
    merged: dict = {}
    for method, spec in specs.items():
        for param in spec.params:
            if param.cli:
                merged.setdefault(param.cli_flag, []).append((method, param))
    return merged


def flag_aliases(specs: dict) -> dict:
    """Parameter name -> flag for parameters a spec spells differently on the command line
    (graph-cut transfer's ``patch`` is ``--block``), so library messages name the flag."""
    return {p.name: p.cli_flag for spec in specs.values() for p in spec.params if p.cli and p.flag}


def _option_help(uses) -> str:
    """One help line: which methods, what, and every default."""
    methods = ", ".join(m for m, _ in uses)
    if uses[0][1].cli_flag.startswith("--no-"):
        methods += ": switch off"
    by_help: dict = {}  # help text -> its methods, in order: a text shared by several is said once
    for m, p in uses:
        by_help.setdefault(p.help, []).append(m)
    if len(by_help) == 1:
        text = f"{methods}: {uses[0][1].help}"
    else:
        text = "; ".join(f"{', '.join(ms)}: {h}" for h, ms in by_help.items())
    lows, highs = {p.low for _, p in uses}, {p.high for _, p in uses}
    if len(lows) == len(highs) == 1 and None not in lows | highs:
        text += f", in [{lows.pop():g}, {highs.pop():g}]"
    defaults = {p.default_help for _, p in uses}
    if len(defaults) == 1:
        text += f" (default: {defaults.pop()})"
    else:
        text += " (default: " + "; ".join(f"{m} {p.default_help}" for m, p in uses) + ")"
    choices = uses[0][1].choices
    if choices:
        text = text.replace(" (default:", f"; one of {', '.join(choices)} (default:", 1)
    return text.replace("%", "%%")


def add_method_options(parser, specs: dict) -> None:
    """One argparse option per flag of :func:`merged_options`, in an argument group."""
    g = parser.add_argument_group(
        "method options", "derived from each method's specification (synth.spec); an option "
        "left unset keeps the method's own default")
    for flag, uses in merged_options(specs).items():
        p = uses[0][1]
        kinds = {q.kind for _, q in uses}
        if len(kinds) != 1:  # pragma: no cover - a spec error, caught by the tests
            raise TypeError(f"option {flag} has different kinds across methods: {kinds}")
        kw = dict(default=None, help=_option_help(uses), dest=p.name)
        if p.kind == "bool":
            kw.update(action="store_const", const=not p.default)
        elif p.kind == "choice":
            kw["choices"] = p.choices
        else:
            kw["type"] = float if p.kind == "float" else int
            kw["metavar"] = p.metavar or "N"
        g.add_argument(flag, **kw)


def method_params(args, specs: dict, method: str) -> dict:
    """Keyword arguments for ``method`` from the options of :func:`add_method_options` that were set."""
    params = {}
    for flag, uses in merged_options(specs).items():
        value = getattr(args, uses[0][1].name)
        if value is None:
            continue
        mine = [p for m, p in uses if m == method]
        if not mine:
            raise UsageError(f"{flag} does not apply to --method {method} "
                             f"(it is for {', '.join(sorted(m for m, _ in uses))})")
        params[mine[0].name] = value
    return params
