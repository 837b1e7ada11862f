"""The ``redundancy`` command line: ``inspect``, ``compare``, ``view``, ``sweep``.

Each subcommand lives in its own module of :mod:`redundancy.cli` with
``add_parser(subparsers)`` and ``run(args) -> int``; adding one is one module
and one line in ``COMMANDS``.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys

from ..exceptions import RedundancyError

#: Subcommand name -> module in redundancy.cli.
COMMANDS = {
    "inspect": "inspect",
    "compare": "compare",
    "view": "view",
    "sweep": "sweep",
    "horizon": "horizon",
    "bench": "bench",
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

#: Exit status when the reader of stdout went away (128 + SIGPIPE, as a tool killed by it).
EXIT_BROKEN_PIPE = 128 + signal.SIGPIPE

#: What an interrupted command says when it does not say more.
INTERRUPTED_DEFAULT = "stopped before it finished, its output is incomplete; run it again"


def preload_laws(argv: list[str] | None) -> RedundancyError | None:
    """Register the laws of installed packages and of every ``--law-file`` before the parser
    is built, so that their names and parameters are options like the built-in laws'.

    Returns:
        The error of a law that did not load (the command reports it), else None.
    """
    from ..laws.plugins import load_entry_point_laws, load_law_file

    early = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    early.add_argument("--law-file", action="append", default=[])
    known, _ = early.parse_known_args(sys.argv[1:] if argv is None else argv)
    try:
        load_entry_point_laws()
        for path in known.law_file:
            load_law_file(path)
    except RedundancyError as err:
        return err
    return None


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    0 on success, 2 on a usage or input error, 130 after Ctrl-C: then one
    line, no traceback; a command says what it saved and how to resume by
    raising ``KeyboardInterrupt(line)`` (``sweep`` does). When the reader of
    stdout closes it early (``redundancy inspect --json | head -c 300``), the
    command stops quietly with 141, as the shell's tools do.
    """
    not_loaded = preload_laws(argv)
    try:
        parser = build_parser()
    except RedundancyError as err:  # a law parameter named like an option
        print(f"redundancy: error: {err}", file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        if not_loaded is not None:
            raise not_loaded
        status = int(args.run(args) or 0)
        sys.stdout.flush()  # a reader gone away is met here, not at the interpreter's exit
        return status
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except RedundancyError as err:
        print(f"redundancy {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        said = err.args[0] if err.args and isinstance(err.args[0], str) else INTERRUPTED_DEFAULT
        print(f"redundancy {args.command}: interrupted: {said}", file=sys.stderr)
        return EXIT_INTERRUPTED


def _silence_stdout() -> None:
    """Point stdout at the null device, so the interpreter's last flush of what the closed
    pipe did not take raises nothing more (Python's documented way, see the signal module)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # a stdout without a file descriptor
        pass


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
