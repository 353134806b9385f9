"""The ``armik`` command line: the composition root of every command.

Exit codes (DESIGN.md): 0 success; 2 bad usage or bad input, with one line on stderr saying what
and where; 1 a runtime failure (port missing, servo not answering). Never a traceback.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn, TextIO

from armik import __version__
from armik.errors import ArmikError, InputError

logger = logging.getLogger("armik")

EXIT_OK, EXIT_RUNTIME, EXIT_USAGE = 0, 1, 2


class UsageError(Exception):
    """Bad command-line usage (exit 2)."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (DESIGN.md: one line on stderr, exit 2)."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message} (see --help)")


# --- armik solve ---------------------------------------------------------------------------------

SOLVE_EXAMPLE = """example:
  echo '{"position": [0, 0.245, 0], "orientation": {"matrix": [[0,0,1],[1,0,0],[0,1,0]]}}' \\
    | armik solve --method optimization
"""


def _add_solve(commands: argparse._SubParsersAction[_Parser]) -> None:
    parser = commands.add_parser(
        "solve",
        help="predict human-like arm postures for hand targets (JSON Lines in, JSON Lines out)",
        description="Read one hand target per line (JSON), write one posture per line (JSON). "
        "Targets are in the body frame of DESIGN.md: origin at the shoulder, X lateral, "
        "Y anterior, Z up, metres; the hand frame's columns are u (fingers), v (thumb), w = u×v.",
        epilog=SOLVE_EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("file", nargs="?", default="-", help="JSON Lines file, or - for stdin")
    parser.add_argument(
        "--method", choices=("optimization", "rules", "middle"), default="optimization"
    )
    parser.add_argument("--side", choices=("right", "left"), default="right")
    parser.add_argument("--body", metavar="FILE", help="body file (default: the shipped one)")
    parser.add_argument(
        "--ergonomics", action="store_true", help="add RULA/REBA/ISO scores to each result"
    )
    parser.set_defaults(run=_run_solve)


def _open_input(name: str) -> TextIO:
    if name == "-":
        return sys.stdin
    try:
        return open(name, encoding="utf-8")  # noqa: SIM115 - closed by the caller
    except OSError as err:
        raise InputError(f"cannot read {name}: {err.strerror}") from err


def _run_solve(args: argparse.Namespace) -> int:
    from armik.config import load_body
    from armik.kinematics.solver import solve
    from armik.solve_io import ergonomics_fields, message_from_result, request_from_message
    from armik.teleop.pose import load_json

    config = load_body(args.body)
    stream = _open_input(args.file)
    try:
        for number, line in enumerate(stream, start=1):
            if not line.strip():
                continue
            try:
                request = request_from_message(load_json(line), config.body, args.side)
            except InputError as err:
                raise InputError(f"{args.file}: line {number}: {err}") from err
            result = solve(
                request.target,
                request.start,
                body=request.body,
                limits=config.limits,
                method=args.method,
                side=args.side,
            )
            message = message_from_result(result)
            if args.ergonomics:
                message.update(ergonomics_fields(result))
            sys.stdout.write(json.dumps(message) + "\n")
            sys.stdout.flush()
    finally:
        if stream is not sys.stdin:
            stream.close()
    return EXIT_OK


# --- the entry point -----------------------------------------------------------------------------

COMMANDS: tuple[Callable[[argparse._SubParsersAction[_Parser]], None], ...] = (_add_solve,)


def build_parser() -> _Parser:
    """The argument parser of every ``armik`` command."""
    parser = _Parser(
        prog="armik",
        description="Human-like (Wang 1999) inverse kinematics and a teleoperation bridge "
        "for anthropomorphic robot arms.",
    )
    parser.add_argument("--version", action="version", version=f"armik {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    commands.required = True
    for add in COMMANDS:
        add(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one ``armik`` command; returns the process exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as err:
        print(str(err), file=sys.stderr)
        return EXIT_USAGE
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.WARNING,
        format="armik: %(levelname)s: %(message)s",
    )
    try:
        code: int = args.run(args)
        return code
    except (InputError, UsageError) as err:
        print(f"armik {args.command}: {err}", file=sys.stderr)
        return EXIT_USAGE
    except ArmikError as err:
        print(f"armik {args.command}: {err}", file=sys.stderr)
        return EXIT_USAGE if _is_config_error(err) else EXIT_RUNTIME
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return EXIT_OK


def _is_config_error(err: Exception) -> bool:
    from armik.errors import ConfigError

    return isinstance(err, ConfigError)


if __name__ == "__main__":
    sys.exit(main())
