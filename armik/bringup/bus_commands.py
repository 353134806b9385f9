"""``armik sim`` and ``armik scan``: servos simulated on a pseudo-terminal, a bus's servos listed.

Both serve bring-up: trying a rig (or ``setup-servos``) on simulated servos before the real ones,
and finding what answers on a real bus at which rate and protocol.
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any

from armik.errors import EXIT_OK, EXIT_RUNTIME, UsageError

if TYPE_CHECKING:
    from armik_hardware.rig import Rig
    from armik_hardware.sim import SimChain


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


def add_sim_command(commands: argparse._SubParsersAction[Any]) -> None:
    """Register ``armik sim``."""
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
        sys.stderr.write(shipped_rig_notice("sim") + "\n")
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

    check_baud(args.baud, "--baud")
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
        serve_forever(server, on_ready=_say_device)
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
        serve_forever(server, on_ready=_say_device)
    finally:
        stop_writing.set()
        thread.join()
        writer.close()
    return EXIT_OK


def add_scan_command(commands: argparse._SubParsersAction[Any]) -> None:
    """Register ``armik scan``."""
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


def check_baud(baud: int | None, option: str) -> None:
    """A baud option: None (the default) or a Dynamixel baud rate; 0 or 12345 is refused.

    Raises:
        UsageError: Not a rate a Dynamixel servo can be set to (a servo would never answer:
            a command waiting for one would wait for ever).
    """
    from armik_hardware.baud import STANDARD_BAUDS

    if baud is not None and baud not in STANDARD_BAUDS:
        choices = ", ".join(str(b) for b in sorted(STANDARD_BAUDS))
        raise UsageError(f"{option} {baud}: not a Dynamixel baud rate ({choices})")


def _run_scan(args: argparse.Namespace) -> int:
    from armik_hardware.baud import SCAN_BAUDS
    from armik_hardware.scan import PROTOCOLS, format_scan, scan_all

    check_baud(args.baud, "--baud")
    bauds = (args.baud,) if args.baud else SCAN_BAUDS
    protocols = (args.protocol,) if args.protocol else PROTOCOLS
    found = scan_all(args.port, bauds, protocols)
    if not found:  # a runtime failure, as DESIGN.md has "servo not answering": scripts see it
        sys.stderr.write(f"armik scan: {format_scan(found)}\n")
        return EXIT_RUNTIME
    sys.stdout.write(format_scan(found) + "\n")
    return EXIT_OK


def _say_device(path: str) -> None:
    """The device path, the first line ``armik sim`` prints (scripts read it)."""
    sys.stdout.write(path + "\n")
    sys.stdout.flush()


__all__ = ["add_scan_command", "add_sim_command", "parse_ids", "sim_chain"]
