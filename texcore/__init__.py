"""The shared base every package imports: image arrays, sizes, argument checks,
the memory guard, seeds, luminance, area resampling, progress bars, BLAS threading,
content caches and connected regions.

Data flows one way: ``texcore`` <- ``synth``, ``mapping``, ``render`` <- ``texsynth``
(the CLI). ``texcore`` imports none of them.
"""
from __future__ import annotations

from .arrays import MAX_SIDE, as_image, parse_size, restore_layout
from .colour import luminance
from .memory import check_memory
from .params import (ClampWarning, InputWarning, ParameterError, TexsynthWarning, check_bool, check_choice,
                     check_float, check_int, check_odd_window, clamp_to_data)
from .resample import area_resize
from .seeds import make_rng, seed_record

__all__ = [
    "MAX_SIDE", "as_image", "parse_size", "restore_layout", "luminance", "area_resize", "check_memory",
    "ClampWarning", "InputWarning", "ParameterError", "TexsynthWarning", "check_bool", "check_choice",
    "check_float", "check_int", "check_odd_window", "clamp_to_data", "make_rng", "seed_record",
]
