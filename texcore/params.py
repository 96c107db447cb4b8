"""Argument checks shared by every package, with one rule per kind of bad argument.

The rule (documented in the README and ``texsynth synth --help``):

* a wrong type, or a value outside its mathematical range (an even window, a
  negative overlap, a tolerance that is NaN) raises :class:`ParameterError`;
* a value valid by itself but larger than the data allows (a window, block or
  patch larger than the exemplar, more pyramid levels than the exemplar has) is
  clamped, with one :class:`ClampWarning` and a record in the result's
  diagnostics (``diagnostics["clamped"]``);
* an inconsistent pair (an overlap at least as large as its block or patch)
  raises :class:`ParameterError`.

Messages name parameters through placeholders so that the library says
``allow_large=True`` while the command line says ``--allow-large``:
``{name}`` renders as the parameter (or its flag), ``{name=}`` as the parameter
with its value (``window=99`` / ``--window 99``).
"""
from __future__ import annotations

import math
import re
import warnings
from numbers import Integral, Real
from typing import Callable, Mapping

__all__ = [
    "ParameterError",
    "TexsynthWarning",
    "ClampWarning",
    "InputWarning",
    "NamedMessage",
    "render_message",
    "check_int",
    "check_float",
    "check_bool",
    "check_choice",
    "check_odd_window",
    "largest_odd",
    "clamp_to_data",
    "warn",
]

_FIELD = re.compile(r"\{(\w+)(=)?\}")


def _fmt_value(v) -> str:
    if isinstance(v, list):
        return repr(tuple(v))
    return str(v)


def render_message(template: str, values: Mapping, flag: Callable[[str], str] | None = None) -> str:
    """Fill ``{name}`` / ``{name=}`` placeholders, in API terms or, with ``flag``, CLI terms.

    Examples
    --------
    >>> t = "{window=} is too large; use a smaller {window} or {allow_large=}"
    >>> v = {"window": 99, "allow_large": True}
    >>> render_message(t, v)
    'window=99 is too large; use a smaller window or allow_large=True'
    >>> render_message(t, v, flag=lambda n: "--" + n.replace("_", "-"))
    '--window 99 is too large; use a smaller --window or --allow-large'
    """

    def sub(m):
        name, with_value = m.group(1), m.group(2)
        label = flag(name) if flag else name
        if not with_value:
            return label
        value = values.get(name)
        if flag:
            if label.startswith("-") and isinstance(value, bool):
                return label if value else f"no {label}"
            return f"{label} {_fmt_value(value)}"
        return f"{name}={value!r}" if isinstance(value, str) else f"{name}={_fmt_value(value)}"

    return _FIELD.sub(sub, template)


class NamedMessage:
    """Shared by the error and the warning: a message template and its values."""

    def _setup(self, name, template, values):
        self.name = name
        self.template = template
        self.values = dict(values or {})
        return render_message(template, self.values)

    def cli_message(self, flag: Callable[[str], str]) -> str:
        """The message with parameters spelled as command-line flags by ``flag``."""
        return render_message(self.template, self.values, flag)


class ParameterError(NamedMessage, ValueError):
    """A bad argument; ``name`` is the parameter, so a CLI can print its flag.

    ``template`` may name parameters as ``{name}`` or ``{name=}`` (see
    :func:`render_message`); ``str(error)`` is the message in API terms.

    Examples
    --------
    >>> e = ParameterError("err_threshold", "{err_threshold} must be >= 0, got -1")
    >>> str(e), e.cli_message(lambda n: "--" + n.replace("_", "-"))
    ('err_threshold must be >= 0, got -1', '--err-threshold must be >= 0, got -1')
    """

    def __init__(self, name: str, template: str, values: Mapping | None = None):
        ValueError.__init__(self, self._setup(name, template, values))


class TexsynthWarning(UserWarning):
    """Base class of the project's warnings."""


class ClampWarning(NamedMessage, TexsynthWarning):
    """A parameter was larger than the data allows and was clamped."""

    def __init__(self, name: str, template: str, values: Mapping | None = None):
        TexsynthWarning.__init__(self, self._setup(name, template, values))


class InputWarning(NamedMessage, TexsynthWarning):
    """The input is valid but degenerate (an empty mask, a one-pixel exemplar)."""

    def __init__(self, name: str, template: str, values: Mapping | None = None):
        TexsynthWarning.__init__(self, self._setup(name, template, values))


_LIBRARY_PACKAGES = ("texcore", "synth", "mapping", "render")


def warn(warning: Warning) -> None:
    """Issue ``warning`` attributed to the first caller outside the library packages,
    so that the warning points at the user's line, whatever the call depth."""
    import sys

    level, frame = 2, sys._getframe(1)
    while frame is not None and frame.f_globals.get("__name__", "").split(".")[0] in _LIBRARY_PACKAGES:
        frame = frame.f_back
        level += 1
    warnings.warn(warning, stacklevel=level)


def _is_int(x) -> bool:
    return isinstance(x, Integral) and not isinstance(x, bool)


def _range_text(low, high, low_open=False, high_open=False) -> str:
    if low is not None and high is not None:
        return f"in {'(' if low_open else '['}{low}, {high}{')' if high_open else ']'}"
    if low is not None:
        return f"{'>' if low_open else '>='} {low}"
    if high is not None:
        return f"{'<' if high_open else '<='} {high}"
    return ""


def check_int(value, name: str, *, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an int within [low, high], or a :class:`ParameterError`.

    >>> check_int(3, "passes", low=0)
    3
    """
    rng = (" " + _range_text(low, high)).rstrip()
    if not _is_int(value):
        raise ParameterError(name, f"{{{name}}} must be an int{rng}, got {value!r}")
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        raise ParameterError(name, f"{{{name}}} must be an int{rng}, got {value}")
    return value


def check_float(value, name: str, *, low: float | None = None, high: float | None = None,
                low_open: bool = False, high_open: bool = False) -> float:
    """``value`` as a finite float within its range, or a :class:`ParameterError`.

    >>> check_float(0.5, "jitter", low=0, high=1)
    0.5
    """
    rng = _range_text(low, high, low_open, high_open)
    if not isinstance(value, Real) or isinstance(value, bool) or not math.isfinite(value):
        raise ParameterError(name, f"{{{name}}} must be a finite number{(' ' + rng).rstrip()}, got {value!r}")
    value = float(value)
    bad = (low is not None and (value < low or (low_open and value == low))) or (
        high is not None and (value > high or (high_open and value == high)))
    if bad:
        raise ParameterError(name, f"{{{name}}} must be {rng}, got {value!r}")
    return value


def check_bool(value, name: str) -> bool:
    """``value`` as a bool (Python or NumPy bool), or a :class:`ParameterError`.

    >>> check_bool(True, "tileable")
    True
    """
    import numpy as np

    if not isinstance(value, (bool, np.bool_)):
        raise ParameterError(name, f"{{{name}}} must be True or False, got {value!r}")
    return bool(value)


def check_choice(value, name: str, choices) -> str:
    """``value`` if it is one of ``choices``, else a :class:`ParameterError`.

    >>> check_choice("entire", "placement", ("random", "entire"))
    'entire'
    """
    if not isinstance(value, str) or value not in choices:
        raise ParameterError(name, f"unknown {{{name}}} {value!r}; choose one of {', '.join(choices)}")
    return value


def largest_odd(n: int) -> int:
    """The largest odd int <= ``n`` (at least 1).

    >>> largest_odd(4), largest_odd(5), largest_odd(0)
    (3, 5, 1)
    """
    return max(1, n if n % 2 else n - 1)


def check_odd_window(window, name: str = "window") -> int:
    """An odd int >= 1, or a :class:`ParameterError` (clamping to the data is separate).

    >>> check_odd_window(7)
    7
    """
    if not _is_int(window):
        raise ParameterError(name, f"{{{name}}} must be an odd int >= 1, got {window!r}")
    window = int(window)
    if window < 1 or window % 2 == 0:
        raise ParameterError(name, f"{{{name}}} must be an odd int >= 1, got {window}")
    return window


def _pair(v):
    return tuple(v) if isinstance(v, (tuple, list)) else (v, v)


def clamp_to_data(name: str, value, limit, why: str, record: dict | None = None, *,
                  values: Mapping | None = None):
    """Clamp ``value`` to ``limit`` with one :class:`ClampWarning`, recorded in ``record``.

    ``value`` and ``limit`` are numbers or (height, width) pairs (clamped per
    axis). ``why`` completes "``name=value`` is larger than ...", e.g. ``"the
    96x96 exemplar"``; it may name parameters (``{name}``) whose ``values``
    are given. Returns the value to use.

    >>> import warnings
    >>> rec = {}
    >>> with warnings.catch_warnings(record=True) as w:
    ...     warnings.simplefilter("always")
    ...     clamp_to_data("patch", 500, 96, "the 96x96 exemplar", rec)
    96
    >>> str(w[0].message), rec
    ('patch=500 is larger than the 96x96 exemplar; using 96', {'patch': {'requested': 500, 'used': 96}})
    """
    pair = isinstance(value, (tuple, list)) or isinstance(limit, (tuple, list))
    if pair:
        v, lim = _pair(value), _pair(limit)
        used = tuple(min(a, b) for a, b in zip(v, lim))
        if used == v:
            return value
        if not isinstance(value, (tuple, list)) and used[0] == used[1]:
            used = used[0]
    else:
        if value <= limit:
            return value
        used = limit
    warn(ClampWarning(name, f"{{{name}=}} is larger than {why}; using {_fmt_value(used)}",
                      {**(values or {}), name: value}))
    if record is not None:
        record[name] = {"requested": list(value) if isinstance(value, tuple) else value,
                        "used": list(used) if isinstance(used, tuple) else used}
    return used
