"""The bundled CC0 sample exemplars, installed as the package ``texsynth.samples``.

This package holds only the PNG files (and ``make_samples.py``, which regenerates
them). It is a regular package so that ``texsynth.samples.__file__`` names the
folder; load the samples with :mod:`texsynth.bundled`, which works the same in an
installed package and in a clone::

    from texsynth.bundled import load_sample, sample_paths
    ex = load_sample("pebbles")      # float32 (96, 96, 3)
    sample_paths()                   # {"brick": Path(...), "grass": ..., ...}
"""
