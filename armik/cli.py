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
    from armik_hardware.rig import Rig
    from armik_hardware.sim import SimChain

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
        raise InputError(f"cannot read {name}: {err.strerror}") from err


#: Solve time ``armik solve`` spends in Python before it loads the compiled loop: about what
#: loading costs (importing numba, reading its cache), so a short job never pays for it and a
#: long one pays at most twice the best choice made in hindsight.
SOLVE_PYTHON_BUDGET_S = 0.6


def _run_solve(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from armik.config import load_body, load_swivel_prior
    from armik.kinematics.posture import rest_posture
    from armik.kinematics.solver import STREAM_PRIOR_STEP_RAD, Solver, defer_loading, solve
    from armik.kinematics.wang_parameters import WangParameters
    from armik.solve_io import ergonomics_fields, message_from_result, request_from_message
    from armik.teleop.pose import load_json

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
                    if first or (path is not None and request.body != path.body):  # goes on
                        start = request.start or (rest_posture() if path is None else path.posture)
                        path = Solver(
                            request.body, config.limits, method=args.method, side=args.side,
                            posture=start, prior=prior, prior_step_rad=None,
                        )  # fmt: skip
                        if not first:  # the path goes on, on the new lengths (DESIGN)
                            path.params, path.prior_step_rad = following, STREAM_PRIOR_STEP_RAD
                    assert path is not None  # narrowing
                    result = path.solve(request.target, elbow_hint=request.elbow_hint)
                    if first:  # later lines go on from here, as Solver.solve_path's do
                        path.params, path.prior_step_rad = following, STREAM_PRIOR_STEP_RAD
            except InputError as err:
                raise InputError(f"{args.file}: line {number}: {err}") from err
            python_s += time.perf_counter() - started
            if python_s > SOLVE_PYTHON_BUDGET_S:
                defer_loading(False)  # the same answers from here on, compiled
            message = message_from_result(result, config.limits)
            if args.ergonomics:
                message.update(ergonomics_fields(result))
            sys.stdout.write(json.dumps(message) + "\n")
            sys.stdout.flush()
    finally:
        defer_loading(deferred_before)
        if stream is not sys.stdin:
            stream.close()
    return EXIT_OK


# --- armik sim / armik scan ----------------------------------------------------------------------


def parse_ids(text: str) -> list[int]:
    """Servo IDs from ``"1-7"``, ``"1,3,5"`` or ``"1-3,7"``.

    Raises:
        UsageError: Not a valid ID list (IDs are 0–252).
    """
    ids: list[int] = []
    try:
        for part in text.split(","):
            low, _, high = part.partition("-")
            first, last = int(low), int(high) if high else int(low)
            ids.extend(range(first, last + 1))
    except ValueError as err:
        raise UsageError(f"--ids {text!r}: expected e.g. 1-7 or 1,2,5") from err
    if not ids:
        raise UsageError(f"--ids {text!r}: no IDs (a range runs low-high, e.g. 1-7)")
    if len(set(ids)) != len(ids) or any(not 0 <= i <= 252 for i in ids):
        raise UsageError(f"--ids {text!r}: IDs must be unique and within 0..252")
    return ids


def _add_sim(commands: argparse._SubParsersAction[_Parser]) -> None:
    parser = commands.add_parser(
        "sim",
        help="serve simulated Dynamixel servos (Protocol 2.0 or 1.0) on a pseudo-terminal",
        description="Serve simulated servos on a pseudo-terminal that dynamixel-sdk (or any "
        "Dynamixel program) opens like a USB adapter. Prints the device path on the first line; "
        "runs until Ctrl-C / SIGTERM.",
        epilog="examples:\n  armik sim --link /tmp/dxl &\n  armik scan --port /tmp/dxl\n"
        "  armik sim --rig --link /tmp/dxl &      # the shipped rig's servos, at its rest pose\n"
        "  armik sim --protocol 1.0 --model ax-12a --link /tmp/dxl &\n"
        "  armik sim --out-of-the-box --rig my_rig.toml --link /tmp/dxl &  # kill -USR1: the next",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--link", metavar="PATH", help="also make PATH a symlink to the device")
    parser.add_argument("--ids", default="1-7", help="servo IDs (default 1-7)")
    parser.add_argument("--model", default="xm430-w350", help="servo model (default xm430-w350)")
    parser.add_argument(
        "--rig",
        nargs="?",
        const="",
        metavar="FILE",
        help="imitate a rig: its IDs, models, rest pose (--rig alone: the shipped rig)",
    )
    parser.add_argument(
        "--arm",
        choices=("left", "right"),
        help="a two-arm rig: serve only the bus this arm's servos are on (one simulator per bus)",
    )
    parser.add_argument(
        "--baud",
        type=int,
        help="the servos' baud rate: they answer only at it (default: the rig's, else 1000000)",
    )
    parser.add_argument(
        "--protocol", type=float, choices=(1.0, 2.0), help="protocol (default 2.0, or the rig's)"
    )
    parser.add_argument(
        "--out-of-the-box",
        action="store_true",
        help="factory servos: every one ID 1 at its factory baud, one plugged in; SIGUSR1 "
        "plugs in the next (as many servos as --ids lists, or with --rig the rig's models in "
        "its order), SIGUSR2 disconnects those plugged in so far",
    )
    parser.add_argument(
        "--wire-timing", action="store_true", help="delay replies by their time on the wire"
    )
    parser.add_argument(
        "--gravity", action="store_true", help="with --rig: a limp joint falls to the rest posture"
    )
    parser.add_argument(
        "--voltage",
        type=float,
        metavar="V",
        help="the supply voltage the servos report (default: their nominal, e.g. 12.0)",
    )
    parser.add_argument(
        "--ambient-c",
        type=float,
        metavar="C",
        help="air temperature the servos start at and cool to (default 30); they heat under load",
    )
    parser.add_argument(
        "--torque-log",
        metavar="FILE.jsonl",
        help="write every torque change the servos see (who, why, where) as it happens",
    )
    parser.set_defaults(run=_run_sim)


def sim_chain(args: argparse.Namespace) -> SimChain:
    """The simulated servos ``armik sim`` serves: a rig's (``--rig`` alone: the shipped one).

    Raises:
        UsageError: ``--gravity`` without a rig, a ``--protocol`` the rig does not speak, or bad
            ``--ids``.
    """
    return _sim_setup(args)[0]


def _sim_rig(path: str | None, arm: str | None) -> Rig:
    """The bus ``armik sim`` serves of a rig file: its only one, or the one ``arm`` is on.

    Raises:
        UsageError: ``--arm`` for a rig without that arm, or a two-bus rig without ``--arm``.
    """
    from armik_hardware.rig_toml import load_bus_rigs

    buses = load_bus_rigs(path)
    name = path or "the shipped rig"
    if arm is None:
        if len(buses) > 1:
            ports = " and ".join(r.bus.port for r in buses)
            raise UsageError(
                f"{name}: the arms are on two buses ({ports}); serve each with its own "
                "simulator: --arm left, and --arm right"
            )
        return buses[0]
    on_arm = [r for r in buses if arm in r.arms]
    if not on_arm:
        raise UsageError(f"--arm {arm}: {name} has no {arm} arm")
    return on_arm[0]


def _sim_setup(args: argparse.Namespace) -> tuple[SimChain, int]:
    """The chain ``armik sim`` serves and the baud its servos answer at."""
    from armik_hardware.sim import make_chain
    from armik_hardware.sim.box import out_of_the_box_chain, set_chain_baud
    from armik_hardware.sim.rig_chain import chain_from_rig
    from armik_hardware.sim.thermal import set_electrical

    from armik.config import shipped_rig_notice

    if args.rig == "":
        print(shipped_rig_notice("sim"), file=sys.stderr)
    baud = args.baud or 1_000_000
    if args.arm is not None and args.rig is None:  # it was ignored without a word
        raise UsageError("--arm picks a bus of a two-arm rig: give the rig with --rig FILE")
    try:
        if args.rig is not None:
            rig = _sim_rig(args.rig or None, args.arm)
            if args.protocol and args.protocol != rig.bus.protocol:
                raise UsageError(
                    f"--protocol {args.protocol} but {args.rig or 'the shipped rig'} says "
                    f"{rig.bus.protocol}"
                )
            if args.out_of_the_box and args.gravity:
                raise UsageError("--gravity: factory servos are no arm yet (not --out-of-the-box)")
            if args.out_of_the_box:  # the rig's models, in its order, each fresh from the box
                models = [s.model for s in rig.servos]
                chain = out_of_the_box_chain(len(models), models=models, protocol=rig.bus.protocol)
            else:
                chain = chain_from_rig(rig, gravity=args.gravity)
                baud = args.baud or rig.bus.baud
        elif args.gravity:
            raise UsageError(
                "--gravity needs --rig (the rest posture is where a limp arm hangs; "
                "--rig alone: the shipped rig)"
            )
        elif args.out_of_the_box:
            chain = out_of_the_box_chain(
                len(parse_ids(args.ids)), args.model, protocol=args.protocol or 2.0
            )
        else:
            chain = make_chain(parse_ids(args.ids), args.model, protocol=args.protocol or 2.0)
        if not args.out_of_the_box:
            set_chain_baud(chain, baud)
        set_electrical(
            chain.servos,
            voltage_v=getattr(args, "voltage", None),
            ambient_c=getattr(args, "ambient_c", None),
        )
    except ValueError as err:
        raise UsageError(str(err)) from err
    return chain, baud


def _run_sim(args: argparse.Namespace) -> int:
    from armik_hardware.sim import PtyServer, serve_forever
    from armik_hardware.sim.box import plug_next, set_aside

    chain, baud = _sim_setup(args)
    if args.link is not None:
        import os

        folder = os.path.dirname(os.path.abspath(args.link))
        if not os.path.isdir(folder) or not os.access(folder, os.W_OK):
            raise UsageError(f"--link {args.link}: cannot make a link in {folder} (no such "
                             "folder, or not writable)")  # fmt: skip
        if os.path.lexists(args.link) and not os.path.islink(args.link):
            raise UsageError(f"--link {args.link} exists and is not a link: give another path")
    if args.out_of_the_box:
        import signal

        signal.signal(signal.SIGUSR1, lambda *_: plug_next(chain))
        signal.signal(signal.SIGUSR2, lambda *_: set_aside(chain))
    server = PtyServer(chain, link=args.link, wire_timing=args.wire_timing, baud=baud)
    if args.torque_log is None:
        serve_forever(server, on_ready=lambda path: print(path, flush=True))
        return EXIT_OK
    import threading

    from armik_hardware.sim.torque_log import TorqueLogWriter

    try:
        writer = TorqueLogWriter(chain, args.torque_log)
    except OSError as err:
        raise UsageError(f"--torque-log {args.torque_log}: {err.strerror}") from err
    stop_writing = threading.Event()
    thread = threading.Thread(target=writer.run, args=(stop_writing,), daemon=True)
    thread.start()
    try:
        serve_forever(server, on_ready=lambda path: print(path, flush=True))
    finally:
        stop_writing.set()
        thread.join()
        writer.close()
    return EXIT_OK


def _add_scan(commands: argparse._SubParsersAction[_Parser]) -> None:
    parser = commands.add_parser(
        "scan",
        help="list the servos on a bus: ID, model, firmware, protocol, baud",
        description="List the servos on a bus. Without --baud/--protocol every standard baud "
        "rate and both protocols are tried (servos out of the box answer at 57600, Protocol "
        "2.0; AX/MX on 1.0 firmware in Protocol 1.0).",
        epilog="examples:\n  armik scan --port /dev/ttyUSB0\n"
        "  armik scan --port /dev/ttyUSB0 --baud 1000000 --protocol 2.0",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--port", required=True, help="serial device, e.g. /dev/ttyUSB0")
    parser.add_argument(
        "--baud", type=int, help="only this baud rate (default: every standard one)"
    )
    parser.add_argument(
        "--protocol", type=float, choices=(1.0, 2.0), help="only this protocol (default: both)"
    )
    parser.set_defaults(run=_run_scan)


def _run_scan(args: argparse.Namespace) -> int:
    from armik_hardware.baud import SCAN_BAUDS, STANDARD_BAUDS
    from armik_hardware.scan import PROTOCOLS, format_scan, scan_all

    if args.baud and args.baud not in STANDARD_BAUDS:
        choices = ", ".join(str(b) for b in sorted(STANDARD_BAUDS))
        raise UsageError(f"--baud {args.baud}: not a Dynamixel baud rate ({choices})")
    bauds = (args.baud,) if args.baud else SCAN_BAUDS
    protocols = (args.protocol,) if args.protocol else PROTOCOLS
    print(format_scan(scan_all(args.port, bauds, protocols)))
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
    """A rig file read as ``armik teleop`` reads it (``armik check`` reports what it refuses)."""
    from armik.teleop.session import load_setup

    return load_setup(path)


def _add_describe(commands: argparse._SubParsersAction[_Parser]) -> None:
    from armik.describe.command import add_describe_commands

    add_describe_commands(commands)


COMMANDS: tuple[Callable[[argparse._SubParsersAction[_Parser]], None], ...] = (
    _add_solve,
    _add_teleop_commands,
    _add_describe,
    _add_sim,
    _add_scan,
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
