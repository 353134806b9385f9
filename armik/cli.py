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
from typing import TYPE_CHECKING, NoReturn, TextIO

from armik import __version__
from armik.errors import ArmikError, ConfigError, InputError
from hardware.errors import BusError, RigError, UnknownModelError

if TYPE_CHECKING:  # the commands import their modules lazily, to keep `armik --help` fast
    from armik.teleop.loop import LoopSummary
    from armik.teleop.sources import PoseSource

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
    if not ids or len(set(ids)) != len(ids) or any(not 0 <= i <= 252 for i in ids):
        raise UsageError(f"--ids {text!r}: IDs must be unique and within 0..252")
    return ids


def _add_sim(commands: argparse._SubParsersAction[_Parser]) -> None:
    parser = commands.add_parser(
        "sim",
        help="serve simulated Dynamixel servos (Protocol 2.0) on a pseudo-terminal",
        description="Serve simulated servos on a pseudo-terminal that dynamixel-sdk (or any "
        "Dynamixel program) opens like a USB adapter. Prints the device path on the first line; "
        "runs until Ctrl-C / SIGTERM.",
        epilog="example:\n  armik sim --link /tmp/dxl &\n  armik scan --port /tmp/dxl",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--link", metavar="PATH", help="also make PATH a symlink to the device")
    parser.add_argument("--ids", default="1-7", help="servo IDs (default 1-7)")
    parser.add_argument("--model", default="xm430-w350", help="servo model (default xm430-w350)")
    parser.add_argument("--rig", metavar="FILE", help="imitate a rig: its IDs, models, rest pose")
    parser.add_argument("--baud", type=int, default=1_000_000, help="baud rate for wire timing")
    parser.add_argument(
        "--wire-timing", action="store_true", help="delay replies by their time on the wire"
    )
    parser.set_defaults(run=_run_sim)


def _run_sim(args: argparse.Namespace) -> int:
    from hardware.rig import load_rig
    from hardware.sim import PtyServer, make_chain, serve_forever
    from hardware.sim.rig_chain import chain_from_rig

    if args.rig:
        chain = chain_from_rig(load_rig(args.rig))
    else:
        chain = make_chain(parse_ids(args.ids), args.model)
    server = PtyServer(chain, link=args.link, wire_timing=args.wire_timing, baud=args.baud)
    serve_forever(server, on_ready=lambda path: print(path, flush=True))
    return EXIT_OK


def _add_scan(commands: argparse._SubParsersAction[_Parser]) -> None:
    parser = commands.add_parser(
        "scan",
        help="list the servos on a bus: ID, model, firmware",
        epilog="example:\n  armik scan --port /dev/ttyUSB0 --baud 1000000",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--port", required=True, help="serial device, e.g. /dev/ttyUSB0")
    parser.add_argument("--baud", type=int, default=1_000_000, help="baud rate (default 1000000)")
    parser.set_defaults(run=_run_scan)


def _run_scan(args: argparse.Namespace) -> int:
    from hardware.scan import format_scan, scan_port

    print(format_scan(scan_port(args.port, args.baud)))
    return EXIT_OK


# --- armik demo / teleop / replay ---------------------------------------------------------------


def _add_demo(commands: argparse._SubParsersAction[_Parser]) -> None:
    from armik.teleop.motions import MOTIONS

    parser = commands.add_parser(
        "demo",
        help="the whole bridge on a simulated rig: a built-in motion → IK → servos (no hardware)",
        description="Start the simulated 7-servo rig on a pseudo-terminal, drive it through the "
        "real dynamixel-sdk with a built-in hand motion, show the live status and a summary, and "
        "write a plot. Motions: "
        + "; ".join(f"{name}: {m.description}" for name, m in MOTIONS.items()),
        epilog="example:\n  armik demo --motion steering_wheel --seconds 12 --plot wheel.png",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--seconds", type=float, help="run length (default: the motion's)")
    parser.add_argument("--motion", choices=sorted(MOTIONS), default="figure8")
    parser.add_argument("--plot", default="armik-demo.png", help="PNG (default %(default)s)")
    parser.add_argument("--record", metavar="FILE.jsonl", help="also keep the recording")
    parser.set_defaults(run=_run_demo)


#: Seconds the demo's hand waits at the motion's start (the start-up alignment takes ~2–3 s).
DEMO_LEAD_IN_S = 3.0


def _run_demo(args: argparse.Namespace) -> int:
    import tempfile
    import time

    from armik.teleop.motions import MOTIONS, with_lead_in
    from armik.teleop.plot import plot_run, trace_from_recording
    from armik.teleop.session import run_demo
    from armik.teleop.sources import MotionSource
    from armik.teleop.status import StatusPrinter, summary_table

    if args.seconds is not None and not args.seconds > 0:
        raise UsageError("--seconds must be positive")
    _check_writable(args.plot, "--plot")
    _check_writable(args.record, "--record")
    # The hand waits at the motion's first pose while the arm aligns to it, then moves.
    motion = with_lead_in(MOTIONS[args.motion], DEMO_LEAD_IN_S)
    seconds = args.seconds if args.seconds is not None else motion.duration_s
    source = MotionSource(motion, time.monotonic, duration_s=seconds)
    printer = StatusPrinter()
    with tempfile.TemporaryDirectory() as scratch:
        record = args.record or f"{scratch}/demo.jsonl"
        print(f"armik demo: {motion.name} for {seconds:g} s on a simulated rig (dynamixel-sdk "
              "over a pseudo-terminal, 1 Mbps wire timing)", flush=True)  # fmt: skip
        summary, setup, device = run_demo(source, duration_s=None, record=record, on_status=printer)
        printer.finish()
        print(f"simulated bus: {device}")
        print(summary_table(summary))
        if args.plot and summary.cycles == 0:
            print("plot: none (no cycle ran)")
        elif args.plot:
            trace = trace_from_recording(record, setup.rig)
            path = plot_run(trace, setup.body.body, args.plot, f"armik demo: {motion.name}")
            print(f"plot: {path}")
    return _loop_exit_code(summary)


def _check_writable(path: str | None, option: str) -> None:
    """Fail before a run, not after it, when an output file cannot be written.

    Raises:
        UsageError: The folder is missing or not writable.
    """
    import os
    from pathlib import Path

    if not path:
        return
    target = Path(path)
    existed = target.exists()
    try:
        with target.open("a"):
            pass
    except OSError as err:
        raise UsageError(f"{option} {path}: cannot write it ({err.strerror})") from err
    if not existed:
        os.unlink(target)


def _check_run_options(args: argparse.Namespace) -> None:
    """--seconds and --rate of teleop and replay.

    Raises:
        UsageError: A non-positive run length or a rate outside (0, 1000] Hz.
    """
    if args.seconds is not None and not args.seconds > 0:
        raise UsageError("--seconds must be positive")
    if args.rate is not None and not 0 < args.rate <= 1000:
        raise UsageError("--rate must be within (0, 1000] Hz")
    _check_writable(args.record, "--record")


def _loop_exit_code(summary: LoopSummary) -> int:
    from armik.teleop.loop import LoopState

    if summary.final_state is LoopState.FAULT:
        print(f"armik: {summary.fault}", file=sys.stderr)
        return EXIT_RUNTIME
    return EXIT_OK


TELEOP_EXAMPLE = """examples:
  armik sim --rig config/rig.toml --link /tmp/dxl &     # or a real rig on /dev/ttyUSB0
  armik teleop --rig config/rig.toml --port /tmp/dxl --source motion:figure8
  armik teleop --rig myrig.toml --source udp://127.0.0.1:9870 --record run.jsonl
  armik teleop --rig myrig.toml --source poses.jsonl --rate 200
"""


def _add_teleop(commands: argparse._SubParsersAction[_Parser]) -> None:
    parser = commands.add_parser(
        "teleop",
        help="drive a rig from a pose stream (UDP, a JSON Lines file or a built-in motion)",
        epilog=TELEOP_EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--rig", required=True, metavar="FILE", help="rig file (TOML)")
    parser.add_argument("--port", help="serial device (default: the rig's [bus] port)")
    parser.add_argument(
        "--source", required=True, help="udp://127.0.0.1:9870, FILE.jsonl or motion:NAME"
    )
    parser.add_argument("--rate", type=float, metavar="HZ", help="control rate (default: rig)")
    parser.add_argument("--seconds", type=float, help="stop after this long")
    parser.add_argument("--record", metavar="FILE.jsonl", help="record every cycle")
    parser.set_defaults(run=_run_teleop)


def _run_teleop(args: argparse.Namespace) -> int:
    from armik.teleop.sources import source_from_spec

    _check_run_options(args)
    source = source_from_spec(args.source)
    return _run_rig_session(args, source)


def _run_rig_session(args: argparse.Namespace, source: PoseSource) -> int:
    import dataclasses

    from armik.teleop.session import load_setup, run_session
    from armik.teleop.status import StatusPrinter, summary_table

    setup = load_setup(args.rig, args.port)
    teleop = setup.teleop
    if args.rate is not None:
        teleop = dataclasses.replace(teleop, rate_hz=args.rate)
    printer = StatusPrinter()
    summary = run_session(
        setup,
        source,
        record=args.record,
        duration_s=args.seconds,
        on_status=printer,
        teleop=teleop,
    )
    printer.finish()
    print(summary_table(summary))
    return _loop_exit_code(summary)


def _add_replay(commands: argparse._SubParsersAction[_Parser]) -> None:
    parser = commands.add_parser(
        "replay",
        help="play a recording's hand poses back into a rig",
        epilog="example:\n  armik replay run.jsonl --rig config/rig.toml --port /tmp/dxl",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("recording", help="a file written by --record")
    parser.add_argument("--rig", required=True, metavar="FILE", help="rig file (TOML)")
    parser.add_argument("--port", help="serial device (default: the rig's [bus] port)")
    parser.add_argument("--rate", type=float, metavar="HZ", help="control rate (default: rig)")
    parser.add_argument("--seconds", type=float, help="stop after this long")
    parser.add_argument("--record", metavar="FILE.jsonl", help="record the replay too")
    parser.set_defaults(run=_run_replay)


def _run_replay(args: argparse.Namespace) -> int:
    import time

    from armik.teleop.replay import RecordingPoseSource

    _check_run_options(args)
    return _run_rig_session(args, RecordingPoseSource(args.recording, time.monotonic))


# --- the entry point -----------------------------------------------------------------------------


def _add_validate(commands: argparse._SubParsersAction[_Parser]) -> None:
    from armik.validate.command import add_fit_weights_command, add_validate_command

    add_validate_command(commands)
    add_fit_weights_command(commands)


def _add_bringup(commands: argparse._SubParsersAction[_Parser]) -> None:
    from armik.bringup.command import add_calibrate_command, add_check_command

    add_check_command(commands)
    add_calibrate_command(commands)


COMMANDS: tuple[Callable[[argparse._SubParsersAction[_Parser]], None], ...] = (
    _add_solve,
    _add_demo,
    _add_teleop,
    _add_replay,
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
    except (ArmikError, BusError) as err:
        print(f"armik {args.command}: {err}", file=sys.stderr)
        return EXIT_USAGE if isinstance(err, _BAD_INPUT) else EXIT_RUNTIME
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return EXIT_OK
    except OSError as err:  # a file or device the command needed (a link, a plot, a port)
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
