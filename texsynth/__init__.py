"""texsynth: the command line, image I/O, benchmarks and reports on top of the
``synth``, ``mapping`` and ``render`` libraries."""

__version__ = "0.1.0"
