"""The ``armik`` command line: the composition root of every command.

Exit codes (README, Usage): 0 success; 2 bad usage or bad input, with one line on stderr saying what
and where; 1 a runtime failure (port missing, servo not answering). Never a traceback.
"""

from __future__ import annotations

import argparse
import io
import json
import logging
import sys
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, NoReturn, TextIO

from armik_hardware.errors import DEVICE_ERRORS, BusError, RigError, UnknownModelError

from armik import __version__
from armik.errors import (
    EXIT_OK,
    EXIT_RUNTIME,
    EXIT_USAGE,
    ArmikError,
    ConfigError,
    InputError,
    UsageError,
)

if TYPE_CHECKING:
    pass

logger = logging.getLogger("armik")


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (one line on stderr, exit 2)."""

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
        "Targets are in the body frame (docs/algorithm.md): origin at the shoulder, X to the "
        "person's right (lateral for a right arm), Y anterior, Z up, metres; the hand frame's "
        "columns are u (fingers), v (thumb), w = u×v.",
        epilog=SOLVE_EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("file", nargs="?", default="-", help="JSON Lines file, or - for stdin")
    parser.add_argument(
        "--method",
        choices=("optimization", "rules", "middle", "human"),
        default="optimization",
        help="Wang's strategies, the middle elbow, or human: optimisation moved towards the "
        "swivel people take (a prior fitted on measured people; default optimization)",
    )
    parser.add_argument("--side", choices=("right", "left"), default="right")
    parser.add_argument("--body", metavar="FILE", help="body file (default: the shipped one)")
    parser.add_argument(
        "--prior", metavar="FILE", help="swivel prior for --method human (default: shipped)"
    )
    parser.add_argument(
        "--path",
        action="store_true",
        help="a trajectory: each line starts from the previous answer unless it gives a start",
    )
    parser.add_argument(
        "--trajectory-dependent",
        action="store_true",
        help="with --path and rules/optimization: the paper's loop alone, whose elbow drifts "
        "lap after lap on a closed path (default: each answer drawn towards the loop's answer "
        "from the path's start, so a closed path repeats)",
    )
    parser.add_argument(
        "--ergonomics", action="store_true", help="add RULA/REBA/ISO scores to each result"
    )
    parser.set_defaults(run=_run_solve)


def _open_input(name: str) -> TextIO:
    """The JSON Lines input, with bytes that are not UTF-8 read as U+FFFD.

    Their line is then an input error naming it (earlier lines answered), not a decoding crash.
    """
    if name == "-":
        if isinstance(sys.stdin, io.TextIOWrapper):
            sys.stdin.reconfigure(errors="replace")
        return sys.stdin
    try:
        return open(name, encoding="utf-8", errors="replace")  # noqa: SIM115 - closed by caller
    except OSError as err:
        raise InputError(f"cannot read {name}: {err.strerror}", source=name) from err


#: Solve time ``armik solve`` spends in Python before it loads the compiled loop: about what
#: loading costs (importing numba, reading its cache), so a short job never pays for it and a
#: long one pays at most twice the best choice made in hindsight.
SOLVE_PYTHON_BUDGET_S = 0.6


def _run_solve(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from armik.config import load_body, load_swivel_prior
    from armik.kinematics.posture import rest_posture
    from armik.kinematics.solver import (
        ANCHORED_METHODS,
        STREAM_PRIOR_STEP_RAD,
        Solver,
        defer_loading,
        solve,
    )
    from armik.kinematics.wang_parameters import WangParameters
    from armik.solve_io import ergonomics_fields, message_from_result, request_from_message
    from armik.teleop.pose import load_json

    if args.trajectory_dependent and not args.path:
        raise UsageError("--trajectory-dependent is about a path's answers; add --path")
    if args.trajectory_dependent and args.method not in ANCHORED_METHODS:
        raise UsageError(
            f"--trajectory-dependent is the paper's loop alone: --method optimization or rules, "
            f"not {args.method}"
        )
    if args.prior is not None and args.method != "human":
        raise UsageError("--prior is the swivel prior of --method human; add --method human")
    config = load_body(args.body)
    prior = load_swivel_prior(args.prior) if args.method == "human" else None
    following = replace(WangParameters(), impose_comfort=False)  # --path: go on from there
    path: Solver | None = None  # --path: one stream through the lines, as Solver.solve_path
    stream = _open_input(args.file)
    python_s = 0.0
    deferred_before = defer_loading(SOLVE_PYTHON_BUDGET_S > 0)
    try:
        for number, line in enumerate(stream, start=1):
            if not line.strip():
                continue
            try:  # a bad field, or a hint the solve refuses (2 m off): named with its line
                request = request_from_message(load_json(line), config.body, args.side)
                started = time.perf_counter()  # the budget counts solves, not parsing
                if not args.path:
                    result = solve(
                        request.target, request.start, body=request.body, limits=config.limits,
                        method=args.method, side=args.side, elbow_hint=request.elbow_hint,
                        prior=prior,
                    )  # fmt: skip
                else:
                    first = path is None or request.start is not None
                    if first:  # a stream from the line's start (or rest), anchored there
                        path = Solver(
                            request.body, config.limits, method=args.method, side=args.side,
                            posture=request.start or rest_posture(), prior=prior,
                            prior_step_rad=None, trajectory_dependent=args.trajectory_dependent,
                        )  # fmt: skip
                    assert path is not None  # narrowing
                    path.body = request.body  # a line's own lengths: the same path goes on
                    result = path.solve(request.target, elbow_hint=request.elbow_hint)
                    if first:  # later lines go on from here, as Solver.solve_path's do
                        path.params, path.prior_step_rad = following, STREAM_PRIOR_STEP_RAD
            except InputError as err:
                raise InputError(
                    f"{args.file}: line {number}: {err}",
                    field=err.field,
                    source=args.file,
                    line=number,
                ) from err
            python_s += time.perf_counter() - started
            if python_s > SOLVE_PYTHON_BUDGET_S:
                defer_loading(False)  # the same answers from here on, compiled
            message = message_from_result(result, config.limits)
            if args.ergonomics:
                message.update(ergonomics_fields(result, config.limits))
            sys.stdout.write(json.dumps(message) + "\n")
            sys.stdout.flush()
    finally:
        defer_loading(deferred_before)
        if stream is not sys.stdin:
            stream.close()
    return EXIT_OK


# --- the entry point -----------------------------------------------------------------------------


def _add_teleop_commands(commands: argparse._SubParsersAction[_Parser]) -> None:
    from armik.teleop.command import add_demo_command, add_replay_command, add_teleop_command
    from armik.teleop.operator_calibrate import add_operator_calibrate_command
    from armik.teleop.send_test import add_send_test_command
    from armik.view.command import add_view_command, add_view_options

    add_demo_command(commands)
    add_teleop_command(commands)
    add_replay_command(commands)
    for name in ("demo", "teleop"):
        add_view_options(commands.choices[name])
    add_view_command(commands)
    add_operator_calibrate_command(commands)
    add_send_test_command(commands)


def _add_validate(commands: argparse._SubParsersAction[_Parser]) -> None:
    from armik.validate.command import add_fit_weights_command, add_validate_command
    from armik.validate.prior_command import add_fit_prior_command

    add_validate_command(commands)
    add_fit_weights_command(commands)
    add_fit_prior_command(commands)


def _add_bringup(commands: argparse._SubParsersAction[_Parser]) -> None:
    from armik.bringup.command import add_calibrate_command, add_check_command
    from armik.bringup.init_rig import add_init_rig_command

    add_init_rig_command(commands)
    add_check_command(commands, _session_reads)
    add_calibrate_command(commands)
    from armik.bringup.setup_command import add_restore_command, add_setup_servos_command

    add_setup_servos_command(commands)
    add_restore_command(commands)


def _session_reads(path: str) -> object:
    """A rig file read as ``armik teleop`` reads it (``armik check`` reports what it refuses).

    Its ``[teleop]`` rate is checked against each bus's watchdog, as a session at that rate
    (no ``--rate``) checks it.
    """
    from armik.teleop.session import load_setup

    setup = load_setup(path)
    for rig in setup.buses or (setup.rig,):
        try:
            setup.teleop.check_bus_watchdog(rig.bus.watchdog_timeout_s)
        except ConfigError as err:
            raise ConfigError(f"{path}: {err}", path=path) from err
    return setup


def _add_describe(commands: argparse._SubParsersAction[_Parser]) -> None:
    from armik.describe.command import add_describe_commands

    add_describe_commands(commands)


def _add_bus_tools(commands: argparse._SubParsersAction[_Parser]) -> None:
    from armik.bringup.bus_commands import add_scan_command, add_sim_command

    add_sim_command(commands)
    add_scan_command(commands)


COMMANDS: tuple[Callable[[argparse._SubParsersAction[_Parser]], None], ...] = (
    _add_solve,
    _add_teleop_commands,
    _add_describe,
    _add_bus_tools,
    _add_bringup,
    _add_validate,
)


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
    try:
        args = build_parser().parse_args(argv)
    except UsageError as err:
        print(str(err), file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:  # building the parser imports numpy: Ctrl-C may land there
        print("armik: interrupted", file=sys.stderr)
        return 130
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
    except (ArmikError, BusError) as err:
        print(f"armik {args.command}: {err}", file=sys.stderr)
        return EXIT_USAGE if isinstance(err, _BAD_INPUT) else EXIT_RUNTIME
    except KeyboardInterrupt:
        print(f"armik {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return EXIT_OK
    except DEVICE_ERRORS as err:  # a file or device the command needed (a link, a plot, a port)
        print(f"armik {args.command}: {err}", file=sys.stderr)
        return EXIT_RUNTIME
    except Exception as err:  # noqa: BLE001 - the last line of defence: never a traceback
        if args.verbose:
            raise
        print(
            f"armik {args.command}: internal error: {type(err).__name__}: {err} "
            "(run with -v for the traceback, and please report it)",
            file=sys.stderr,
        )
        return EXIT_RUNTIME


#: Errors that mean "the user's input or files are wrong" (exit 2) rather than a runtime fault.
_BAD_INPUT = (ConfigError, RigError, UnknownModelError)


if __name__ == "__main__":
    sys.exit(main())
