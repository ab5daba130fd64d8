"""The ``activeseat`` command line: one sub-command per task, bad input reported in one line.

Each ``activeseat/cmd_*.py`` module adds its sub-commands with ``register(subparsers)``; a
sub-command's handler takes the parsed arguments and returns the exit code. Controller kinds
and plants of installed plug-ins (entry points ``activeseat.controllers``,
``activeseat.plants``) are loaded first. An
:class:`seatbase.errors.InputError` (or an unreadable file) anywhere below is printed as
``activeseat: error: ...`` with exit code 2 and no traceback.
"""

from __future__ import annotations

import argparse
import sys

from activeseat import (
    cmd_benchmark,
    cmd_check,
    cmd_design,
    cmd_fit,
    cmd_robustness,
    cmd_sweep,
    cmd_sysid,
    pipeline,
)
from design.plugins import load_plugins
from seatbase.errors import InputError

EXIT_BAD_INPUT = 2


class _OneLineParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line and exit with code 2."""

    def error(self, message: str) -> None:
        raise InputError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    """Return the parser with every sub-command registered (after loading the plug-ins'
    controller kinds and plants, :func:`design.plugins.load_plugins`, so that the choices and
    help texts hold them)."""
    load_plugins()
    parser = _OneLineParser(
        prog="activeseat",
        description="Active seat vibration control workbench: fit biodynamic models, identify "
        "the seat's paths, design, benchmark and export adaptive controllers.",
    )
    subparsers = parser.add_subparsers(dest="command", required=True, parser_class=_OneLineParser)
    for module in (pipeline, cmd_fit, cmd_sysid, cmd_check, cmd_design, cmd_benchmark,
                   cmd_sweep, cmd_robustness):
        module.register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit code (0 success, 2 bad input)."""
    try:
        args = build_parser().parse_args(argv)
        return int(args.handler(args) or 0)
    except InputError as error:
        print(f"activeseat: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as error:
        where = f" {error.filename}" if getattr(error, "filename", None) else ""
        print(f"activeseat: error:{where}: {error.strerror or error}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
