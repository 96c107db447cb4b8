"""The ``texsynth`` command line.

Exit status: 0 on success, 1 when a check fails (``tiling``) or on an internal
error, 2 on bad usage or bad input (one line ``texsynth: error: ...`` on stderr,
no traceback), 130 when interrupted.
"""
from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
import warnings

from texcore.memory import limit_arenas
from texcore.params import NamedMessage, ParameterError, TexsynthWarning

from . import __version__
from .clitools import UsageError

#: Subcommand modules under texsynth.commands, in the order --help lists them.
COMMANDS = ("synth", "batch", "seamless", "transfer", "wang", "render", "tiling", "report", "bench", "demo")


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
        # A subcommand that fails to import is a broken install: let it show.
        importlib.import_module(f".commands.{name}", __package__).register(sub)
    return parser


def flag_names(parser: argparse.ArgumentParser) -> dict:
    """Parameter name (argparse ``dest``) -> its long flag, over every subcommand,
    so library messages can be printed in command-line terms."""
    names: dict = {}
    todo = [parser]
    while todo:
        p = todo.pop()
        for action in p._actions:  # argparse has no public accessor
            if isinstance(action, argparse._SubParsersAction):
                todo.extend(action.choices.values())
            elif action.option_strings:
                names[action.dest] = max(action.option_strings, key=len)
            elif action.dest not in (None, argparse.SUPPRESS):
                names.setdefault(action.dest, action.metavar or action.dest.upper())
    names.setdefault("exemplar", "INPUT")
    return names


def _flag_function(parser, aliases=None):
    names = {**(flag_names(parser) if parser is not None else {}), **(aliases or {})}
    return lambda name: names.get(name, name)


def cli_text(message, parser=None, aliases=None) -> str:
    """A library error or warning in command-line terms (``--allow-large``, not
    ``allow_large=True``); ``aliases`` maps parameters a subcommand spells
    differently (``{"patch": "--block"}``)."""
    if isinstance(message, NamedMessage):
        return message.cli_message(_flag_function(parser, aliases))
    return str(message)


# An option value that starts with "-" and a digit ("--size -5x10") reads to
# argparse as an unknown option: glue it to its option so the option's own
# check refuses it with a clear message.
_NEGATIVE_VALUE = re.compile(r"^-\d")


def _glue_negative_values(argv):
    out = []
    for arg in argv:
        if out and out[-1].startswith("--") and "=" not in out[-1] and _NEGATIVE_VALUE.match(arg):
            out[-1] = f"{out[-1]}={arg}"
        else:
            out.append(arg)
    return out


def main(argv=None) -> int:
    """Entry point of the ``texsynth`` console script."""
    # One malloc arena for the worker threads (texcore.memory.limit_arenas):
    # less peak RSS, the same results.
    limit_arenas(1)
    parser, args = None, None
    try:
        parser = build_parser()
        argv = _glue_negative_values(list(sys.argv[1:] if argv is None else argv))
        args = parser.parse_args(argv)
        if not getattr(args, "run", None):
            raise UsageError("no command given (see 'texsynth --help')")
        with warnings.catch_warnings():
            warnings.simplefilter("always", TexsynthWarning)
            warnings.showwarning = _warning_printer(parser, getattr(args, "quiet", False),
                                                    getattr(args, "flag_aliases", None))
            return int(args.run(args) or 0)
    except UsageError as exc:
        print(f"texsynth: error: {exc}", file=sys.stderr)
        return 2
    except ParameterError as exc:  # the library's validation, named in CLI terms
        print(f"texsynth: error: {cli_text(exc, parser, getattr(args, 'flag_aliases', None))}",
              file=sys.stderr)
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


def _warning_printer(parser, quiet: bool, aliases=None):
    """Project warnings as one ``texsynth: warning:`` line in CLI terms, each line once per command
    (the demo runs four methods on one sample); others as usual."""
    default = warnings.showwarning
    shown = set()

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, TexsynthWarning):
            text = f"texsynth: warning: {cli_text(message, parser, aliases)}"
            if not quiet and text not in shown:
                shown.add(text)
                print(text, file=sys.stderr)
            return
        default(message, category, filename, lineno, file, line)

    return show


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
