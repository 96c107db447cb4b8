"""The ``texsynth`` command line.

Exit status: 0 on success, 1 when a check fails (``tiling``) or on an internal
error, 2 on bad usage or bad input (one line ``texsynth: error: ...`` on stderr,
no traceback), 130 when interrupted.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys

from . import __version__
from .clitools import UsageError

#: Subcommand modules under texsynth.commands, in the order --help lists them.
COMMANDS = ("synth", "render", "tiling", "report", "bench", "demo")


class _Parser(argparse.ArgumentParser):
    """argparse with the one-line error the CLI promises (no usage dump)."""

    def error(self, message):
        raise UsageError(f"{message} (see '{self.prog} --help')")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="texsynth",
        description=(
            "Texture synthesis from an example image (Efros-Leung, image quilting, "
            "graph-cut textures), texture mapping and shading, and comparison reports."
        ),
        epilog="Run 'texsynth COMMAND --help' for a command's options.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"texsynth {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        try:
            module = importlib.import_module(f".commands.{name}", __package__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__package__}.commands.{name}":
                raise
            continue  # a subcommand that is not installed is simply not offered
        module.register(sub)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``texsynth`` console script."""
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, "run", None):
            raise UsageError("no command given (see 'texsynth --help')")
        return int(args.run(args) or 0)
    except UsageError as exc:
        print(f"texsynth: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:  # the library's validation: bad input, not a bug
        print(f"texsynth: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("texsynth: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print("texsynth: error: out of memory; try a smaller --size", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 1
    except Exception as exc:  # noqa: BLE001 - the last line of defence
        if os.environ.get("TEXSYNTH_DEBUG"):
            raise
        print(
            f"texsynth: internal error: {type(exc).__name__}: {exc} "
            "(set TEXSYNTH_DEBUG=1 for a traceback)",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
