"""The teleoperation commands: ``armik demo``, ``armik teleop`` and ``armik replay``.

Registered by ``armik.cli`` (the composition root); the same exit-code and one-line-error
conventions (``UsageError`` → 2, a servo fault → 1 naming the servo).
"""

from __future__ import annotations

import argparse
import logging
import sys
from typing import TYPE_CHECKING, Any

from armik.config import check_writable
from armik.errors import EXIT_OK, EXIT_RUNTIME, UsageError

if TYPE_CHECKING:
    from collections.abc import Sequence

    from armik.teleop.arm_routing import Binding
    from armik.teleop.bus_watch import StoppedWhileLowering
    from armik.teleop.loop import LoopSummary
    from armik.teleop.session import SessionSetup
    from armik.teleop.sources import PoseSource
    from armik.teleop.status import StatusPrinter


logger = logging.getLogger(__name__)


def add_demo_command(commands: argparse._SubParsersAction[Any]) -> None:
    """Register ``armik demo``."""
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
    parser.add_argument(
        "--two-arms",
        action="store_true",
        help="two simulated arms with grippers (the shipped two_arms.toml): the right hand "
        "moves the motion, the left hand its mirror image",
    )
    parser.add_argument(
        "--rig", metavar="FILE", help="simulate this rig file instead (e.g. config/rig-ax12.toml)"
    )
    parser.set_defaults(run=_run_demo)


#: Seconds the demo's hand waits at the motion's start (the start-up alignment takes ~2–3 s).
DEMO_LEAD_IN_S = 3.0


def _run_demo(args: argparse.Namespace) -> int:
    import tempfile
    import time

    from armik.teleop.bus_watch import StoppedWhileLowering
    from armik.teleop.motions import MOTIONS, with_lead_in
    from armik.teleop.plot import plot_run, trace_from_recording
    from armik.teleop.session import run_demo
    from armik.teleop.sources import MotionSource
    from armik.teleop.status import StatusPrinter, summary_table

    if args.seconds is not None and not args.seconds > 0:
        raise UsageError("--seconds must be positive")
    check_writable(args.plot, "--plot")
    check_writable(args.record, "--record", [("--plot", args.plot)])
    # The hand waits at the motion's first pose while the arm aligns to it, then moves.
    motion = with_lead_in(MOTIONS[args.motion], DEMO_LEAD_IN_S)
    seconds = args.seconds if args.seconds is not None else motion.duration_s
    source = MotionSource(motion, time.monotonic, duration_s=seconds)
    rig_path = demo_rig_path(args)
    feed, bindings = _demo_sources(rig_path, source, motion, seconds, args.two_arms)
    printer = StatusPrinter()
    with tempfile.TemporaryDirectory() as scratch:
        record = args.record or f"{scratch}/demo.jsonl"
        print(f"armik demo: {motion.name} for {seconds:g} s on a simulated rig (dynamixel-sdk "
              "over a pseudo-terminal, 1 Mbps wire timing)", flush=True)  # fmt: skip
        try:
            summary, setup, device = run_demo(
                None if bindings else feed,
                bindings=bindings,
                rig_path=rig_path,
                duration_s=None,
                record=record,
                on_status=printer,
                notify=printer.note,
                on_cycle=getattr(args, "on_cycle", None),  # --view (armik.view.command)
            )
        except StoppedWhileLowering as stop:
            return _summary_of_a_stopped_exit(printer, stop)
        printer.finish()
        print(f"simulated bus: {device}")
        print(summary_table(summary))
        if args.plot and summary.cycles == 0:
            print("plot: none (no cycle ran)")
        elif args.plot:
            traces: Any = trace_from_recording(record, setup.rig, side=setup.teleop.side)
            if setup.arms:  # two arms: one figure of both
                traces = [trace_from_recording(record, a.rig, arm=a.arm) for a in setup.arms]
            path = plot_run(traces, setup.body.body, args.plot, demo_title(motion.name, summary))
            print(f"plot: {path}")
    return _loop_exit_code(summary)


def demo_title(motion: str, summary: LoopSummary) -> str:
    """The demo plot's title: the motion, both arms if two, and how the run ended if badly.

    A plot of a run that faulted, or whose lowering failed, says so: without it the figure of a
    servo fault looks like a motion that simply ended.
    """
    title = f"armik demo: {motion}" + (" (both arms)" if summary.arms else "")
    if summary.fault is not None:
        title += f" — ended {summary.final_state.value}: {summary.stop_reason}"
    elif summary.after_stop is not None:
        title += " — the arm did not get to rest"
    return title


def demo_rig_path(args: argparse.Namespace) -> Any:
    """The rig file a command runs: ``--rig``, else the shipped two-arm file for ``--two-arms``.

    None: the shipped one-arm rig. The view (``--view``/``--save``) draws the same rig.
    """
    rig_path = getattr(args, "rig", None)
    if rig_path is None and getattr(args, "two_arms", False):
        from armik.config import shipped_config_path

        rig_path = shipped_config_path("two_arms.toml")
    return rig_path


def _demo_sources(
    rig_path: Any, source: PoseSource, motion: Any, seconds: float, two_arms: bool
) -> tuple[PoseSource, list[Any]]:
    """The demo's motion for the rig's arms: (the one arm's source, or the two arms' bindings).

    The motions are a right hand's: a two-arm rig's left arm, or a one-arm left rig, takes
    their mirror image (a left rig was fed the right hand's motion, a reach across
    its body that held in a quarter of the cycles).

    Raises:
        UsageError: ``--two-arms`` with a one-arm ``--rig``.
    """
    import time

    from armik.teleop.arm_routing import Binding
    from armik.teleop.session import load_setup
    from armik.teleop.sources import MotionSource
    from armik.teleop.two_hands import MirroredSource

    if rig_path is None:
        return source, []
    setup = load_setup(rig_path)
    if not setup.arms:
        if two_arms:
            raise UsageError(
                f"--two-arms: {rig_path} has one arm; give a two-arm rig with --rig, or leave "
                "--rig out for the shipped one"
            )
        return (MirroredSource(source) if setup.teleop.side == "left" else source), []
    left = MirroredSource(MotionSource(motion, time.monotonic, duration_s=seconds))
    return source, [Binding(source, "right"), Binding(left, "left")]


def _check_run_options(args: argparse.Namespace) -> None:
    """--seconds and --rate of teleop and replay.

    Raises:
        UsageError: A non-positive run length or a rate outside (0, 1000] Hz.
    """
    from armik.teleop.states import MAX_RATE_HZ

    if args.seconds is not None and not args.seconds > 0:
        raise UsageError("--seconds must be positive")
    if args.rate is not None and not 0 < args.rate <= MAX_RATE_HZ:
        raise UsageError(f"--rate must be within (0, {MAX_RATE_HZ:g}] Hz")
    read = [("recording", getattr(args, "recording", None))]  # replay's; teleop's sources
    read += [("--source", _bound_spec(spec)[1]) for spec in getattr(args, "source", None) or []]
    check_writable(args.record, "--record", read)


def _summary_of_a_stopped_exit(printer: StatusPrinter, stop: StoppedWhileLowering) -> int:
    """A run whose lowering a second Ctrl-C or a signal cut short: its summary, then its code.

    The summary holds how the run ended (a fault, say) and, in its "after the stop" row, that
    the arm is left holding; the exit code is the interrupt's (130, 143 for SIGTERM).
    """
    from armik.teleop.status import summary_table

    printer.finish()
    print(summary_table(stop.summary))
    if stop.summary.fault is not None:
        print(f"armik: {stop.summary.fault}", file=sys.stderr)
    return int(stop.code) if isinstance(stop.code, int) else EXIT_RUNTIME


def _loop_exit_code(summary: LoopSummary) -> int:
    from armik.teleop.loop import LoopState

    if summary.final_state is LoopState.FAULT:
        print(f"armik: {summary.fault}", file=sys.stderr)
        return EXIT_RUNTIME
    if summary.after_stop is not None:  # lowering failed: the summary above, then why
        print(f"armik: {summary.after_stop}", file=sys.stderr)
        return EXIT_RUNTIME
    return EXIT_OK


TELEOP_EXAMPLE = """examples:
  armik sim --rig --link /tmp/dxl &     # the shipped rig, simulated (a real one: /dev/ttyUSB0)
  armik teleop --port /tmp/dxl --source udp://127.0.0.1:9870   # then: armik send-test
  armik teleop --port /tmp/dxl --source motion:figure8         # no --rig: the shipped rig
  armik teleop --rig myrig.toml --source udp://127.0.0.1:9870 --record run.jsonl
  armik teleop --rig myrig.toml --source poses.jsonl --rate 200
  armik teleop --rig myrig.toml --source webxr          # then open http://localhost:8765/
  armik teleop --rig myrig.toml --source webxr://0.0.0.0:8765 --cert cert.pem --key key.pem
"""


def add_teleop_command(commands: argparse._SubParsersAction[Any]) -> None:
    """Register ``armik teleop``."""
    parser = commands.add_parser(
        "teleop",
        help="drive a rig from a pose stream (UDP, WebXR, ZeroMQ, a webcam, a file, a motion)",
        epilog=TELEOP_EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--rig", metavar="FILE", help="rig file (TOML; default: the shipped one)")
    parser.add_argument("--port", help="serial device (default: the rig's [bus] port)")
    parser.add_argument(
        "--source",
        required=True,
        action="append",
        help="udp://127.0.0.1:9870, zmq://127.0.0.1:5556 (pip install 'armik[zmq]'), "
        "webxr or webxr://HOST:PORT (a browser page; pip install 'armik[webxr]'), "
        "mediapipe[:CAMERA|FILE] (a webcam; pip install 'armik[webcam]'), "
        "FILE.jsonl or motion:NAME; two arms: left=SPEC / right=SPEC binds a source to an arm "
        '(repeat --source), else each message\'s "arm" says (default: right)',
    )
    add_tls_options(parser)
    parser.add_argument("--rate", type=float, metavar="HZ", help="control rate (default: rig)")
    parser.add_argument("--seconds", type=float, help="stop after this long")
    parser.add_argument("--record", metavar="FILE.jsonl", help="record every cycle")
    parser.add_argument(
        "--lower-to-configure",
        action="store_true",
        help="if servos hold the arm (torque on) and need an EEPROM change, lower the arm to "
        "rest under control and turn their torque off there first (default: refuse)",
    )
    parser.set_defaults(run=_run_teleop)


def add_tls_options(parser: argparse.ArgumentParser) -> None:
    """``--cert``/``--key``: serve the WebXR page over HTTPS (a headset on the LAN needs it)."""
    parser.add_argument("--cert", metavar="FILE.pem", help="webxr: TLS certificate (HTTPS)")
    parser.add_argument("--key", metavar="FILE.pem", help="webxr: the certificate's private key")


def open_source(
    args: argparse.Namespace, spec: str | None = None, arm: str | None = None
) -> PoseSource:
    """The ``--source`` of a command (or ``spec``, bound to ``arm``), with ``--cert``/``--key``.

    Says where to browse for a page the source serves.

    Raises:
        UsageError: Only one of ``--cert`` and ``--key``.
    """
    from armik.teleop.sources import source_from_spec

    if (args.cert is None) != (args.key is None):
        raise UsageError("--cert and --key go together (a certificate and its private key)")
    tls = None
    if args.cert is not None:
        from armik.teleop.webxr_source import TlsFiles

        tls = TlsFiles(args.cert, args.key)
    source = source_from_spec(args.source if spec is None else spec, tls=tls, arm=arm)
    if getattr(source, "port_picked", False):  # udp://HOST:0: the system's pick
        name = source.name  # type: ignore[attr-defined]
        print(f"armik: listening for poses on {name} (port 0: this one)", file=sys.stderr)
    url = getattr(source, "url", None)
    if url is not None:
        for wildcard in ("//0.0.0.0:", "//[::]:"):
            url = url.replace(wildcard, "//THIS-MACHINES-LAN-ADDRESS:")
        print(f"armik: open {url} in the headset's or phone's browser", file=sys.stderr)
    return source


def _run_teleop(args: argparse.Namespace) -> int:
    from armik.teleop.arm_routing import Binding

    _check_run_options(args)
    bound = [_bound_spec(spec) for spec in args.source]
    arms = [arm for arm, _ in bound if arm is not None]
    twice = sorted({arm for arm in arms if arms.count(arm) > 1})
    if twice:  # two streams into one arm and none into the other: a typo for the other arm
        raise UsageError(
            f"--source: {twice[0]}= given twice; bind one source to each arm (left= and right=), "
            "or give one unbound source that carries both hands"
        )
    unbound = len(bound) - len(arms)
    if unbound > 1 or (unbound and arms):  # an arm would follow two sources, in turns
        given = f"{unbound} times without an arm" if unbound > 1 else "both bound and unbound"
        raise UsageError(
            f"--source given {given}; bind one source to each arm (left= and right=), or give "
            "one unbound source that carries both hands"
        )
    bindings: list[Binding] = []
    try:
        for arm, spec in bound:
            bindings.append(Binding(open_source(args, spec, arm), arm))
        if len(bindings) == 1 and bindings[0].arm is None:
            return _run_rig_session(args, bindings[0].source)
        return _run_rig_session(args, None, bindings)
    finally:
        for binding in bindings:  # also when the rig file is refused: a page's server must stop
            binding.source.close()


def _bound_spec(spec: str) -> tuple[str | None, str]:
    """``left=udp://…`` → ("left", "udp://…"); a spec without an arm → (None, spec)."""
    arm, sep, rest = spec.partition("=")
    if sep and arm in ("left", "right"):
        if not rest:
            raise UsageError(f"--source {spec}: give a source after {arm}=")
        return arm, rest
    if sep and arm.isalpha() and "://" in rest:  # ``middle=udp://…``: an arm that is not one
        raise UsageError(f"--source {spec}: '{arm}=' names no arm; bind with left= or right=")
    return None, spec


def _run_rig_session(
    args: argparse.Namespace,
    source: PoseSource | None,
    bindings: Sequence[Binding] = (),
    setup: SessionSetup | None = None,
) -> int:
    """Run a teleop or replay session on the rig of ``args`` (``setup``, if already loaded)."""
    import dataclasses

    from armik.teleop.bus_watch import StoppedWhileLowering
    from armik.teleop.session import load_setup, run_session
    from armik.teleop.status import StatusPrinter, summary_table

    if args.rig is None:
        from armik.config import shipped_rig_notice

        print(shipped_rig_notice(args.command), file=sys.stderr)
    if setup is None:
        setup = load_setup(args.rig, args.port)
    if not setup.arms and source is not None:
        read_the_rigs_arm(source, setup.teleop.side)
    if not setup.arms and (source is None or bindings):
        if len(bindings) != 1 or bindings[0].arm != setup.teleop.side:
            raise UsageError(
                f"--source: {setup.rig_path} has one arm ({setup.teleop.side}): give one source"
            )
        source, bindings = bindings[0].source, ()
    teleop = setup.teleop
    if args.rate is not None:
        teleop = dataclasses.replace(teleop, rate_hz=args.rate)
    printer = StatusPrinter()
    try:
        summary = run_session(
            setup,
            source,
            record=args.record,
            duration_s=args.seconds,
            on_status=printer,
            teleop=teleop,
            lower_to_configure=args.lower_to_configure,
            notify=printer.note,
            on_cycle=getattr(args, "on_cycle", None),  # --view (armik.view.command)
            bindings=bindings,
        )
    except StoppedWhileLowering as stop:
        return _summary_of_a_stopped_exit(printer, stop)
    printer.finish()
    print(summary_table(summary))
    return _loop_exit_code(summary)


def add_replay_command(commands: argparse._SubParsersAction[Any]) -> None:
    """Register ``armik replay``."""
    parser = commands.add_parser(
        "replay",
        help="play a recording's hand poses back into a rig",
        epilog="example:\n  armik replay run.jsonl --rig my_rig.toml --port /tmp/dxl",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("recording", help="a file written by --record")
    parser.add_argument(
        "--rig", metavar="FILE", help="rig file (TOML; default: the one the recording names)"
    )
    parser.add_argument("--port", help="serial device (default: the rig's [bus] port)")
    parser.add_argument("--rate", type=float, metavar="HZ", help="control rate (default: rig)")
    parser.add_argument("--seconds", type=float, help="stop after this long")
    parser.add_argument("--record", metavar="FILE.jsonl", help="record the replay too")
    parser.add_argument(
        "--lower-to-configure",
        action="store_true",
        help="if servos hold the arm (torque on) and need an EEPROM change, lower the arm to "
        "rest under control and turn their torque off there first (default: refuse)",
    )
    parser.set_defaults(run=_run_replay)


def _replay_rig(args: argparse.Namespace, header: Any) -> str | None:
    """The rig a replay runs on: ``--rig``, else the recording's own (said if it is gone)."""
    from armik.teleop.recording import recorded_rig_path

    if args.rig is not None or header.rig_path is None:
        return args.rig  # type: ignore[no-any-return]
    found = recorded_rig_path(header.rig_path, args.recording)
    if found is None:
        logger.warning(
            "%s was recorded on %s, which is gone (--rig FILE names the rig to replay on)",
            args.recording,
            header.rig_path,
        )
    return found


def read_the_rigs_arm(source: Any, side: str) -> None:
    """Make an unbound webcam read the operator's arm on the one-arm rig's side.

    A webcam reads one of the operator's arms (its ``side``; the right by default): on a left
    rig, unbound, it drove the left arm with the operator's right one. The other sources carry
    no side: their poses are for whatever arm the rig has.
    """
    if isinstance(getattr(source, "side", None), str):
        source.side = side


def _run_replay(args: argparse.Namespace) -> int:
    import time

    from armik.teleop.recording import config_hash, session_config
    from armik.teleop.replay import RecordingPoseSource
    from armik.teleop.session import load_setup

    _check_run_options(args)
    source = RecordingPoseSource(args.recording, time.monotonic)
    try:
        args.rig = _replay_rig(args, source.header)  # the session's shipped-rig notice reads it
        setup = load_setup(args.rig, args.port)
        rig_rate_hz = setup.teleop.rate_hz
        rate_hz = rig_rate_hz if args.rate is None else args.rate
        if config_hash(session_config(setup.raw, rate_hz, rig_rate_hz)) != (
            source.header.config_sha256
        ):
            logger.warning(
                "%s at %g Hz is not the configuration %s was recorded with: its poses go "
                "through this rig's [operator] mapping, filter and limits at this rate, so the "
                "commands will differ",
                setup.rig_path,
                rate_hz,
                args.recording,
            )
        if len(source.recorded_arms) > 1 and not setup.arms:  # its other arm's poses would vanish
            raise UsageError(
                f"{args.recording} is a two-arm recording ({', '.join(source.recorded_arms)}) "
                f"and {setup.rig_path} has one arm: give its two-arm rig with --rig FILE"
            )
        if not source.recorded_arms and setup.arms:  # which arm? one would follow, one idle
            raise UsageError(
                f"{args.recording} is a one-arm recording and {setup.rig_path} has two arms: "
                "give its one-arm rig with --rig FILE (armik view refuses it too)"
            )
    except BaseException:
        source.close()
        raise
    return _run_rig_session(args, source, setup=setup)
