"""The ``redundancy`` command line: ``inspect``, ``compare``, ``view``, ``sweep``.

Each subcommand lives in its own module of :mod:`redundancy.cli` with
``add_parser(subparsers)`` and ``run(args) -> int``; adding one is one module
and one line in ``COMMANDS``.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ..exceptions import RedundancyError

#: Subcommand name -> module in redundancy.cli.
COMMANDS = {
    "inspect": "inspect",
    "compare": "compare",
    "view": "view",
    "sweep": "sweep",
    "horizon": "horizon",
}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand of :data:`COMMANDS`."""
    parser = argparse.ArgumentParser(
        prog="redundancy",
        description="Dynamic redundancy resolution of robot manipulators (Ma 1996 and peers).",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(f"redundancy.cli.{module_name}")
        module.add_parser(subparsers, name)
    return parser


#: Exit status after Ctrl-C (128 + SIGINT, the shells' convention).
EXIT_INTERRUPTED = 130

#: What an interrupted command says when it does not say more.
INTERRUPTED_DEFAULT = "stopped before it finished, its output is incomplete; run it again"


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    0 on success, 2 on a usage or input error, 130 after Ctrl-C: then one
    line, no traceback; a command says what it saved and how to resume by
    raising ``KeyboardInterrupt(line)`` (``sweep`` does).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.run(args) or 0)
    except RedundancyError as err:
        print(f"redundancy {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        said = err.args[0] if err.args and isinstance(err.args[0], str) else INTERRUPTED_DEFAULT
        print(f"redundancy {args.command}: interrupted: {said}", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
