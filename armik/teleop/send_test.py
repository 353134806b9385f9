"""``armik send-test``: stream a built-in motion as pose messages to a running ``armik teleop``.

A new user's first live run needs a sender; this is one. It samples a built-in motion
(`armik.teleop.motions.MOTIONS`) at a fixed rate and sends each pose as one JSON datagram (the
pose message of docs/teleop.md, body frame, ``"enabled": true``) to ``udp://127.0.0.1:9870`` by
default, where ``armik teleop --source udp://127.0.0.1:9870`` listens. The hand first waits at
the motion's start (``LEAD_IN_S``) while the arm aligns to it; a ``"gripper"`` value closes and
opens the hand once every ``GRIPPER_PERIOD_S``, for a rig with a ``[gripper]``.

The poses are in the body frame: with the shipped rig's identity ``[operator]`` mapping they are
what the arm reaches; a rig calibrated to a device maps them like that device's poses.
"""

from __future__ import annotations

import argparse
import json
import math
import socket
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TextIO
from urllib.parse import urlsplit

from armik.errors import EXIT_OK, UsageError
from armik.teleop.motions import MOTIONS, Motion, with_lead_in
from armik.teleop.pose import message_from_pose, pose_from_message
from armik.teleop.sources import DEFAULT_UDP_PORT, udp_family
from armik.teleop.two_hands import mirrored

__all__ = [
    "GRIPPER_PERIOD_S",
    "LEAD_IN_S",
    "SendReport",
    "add_send_test_command",
    "gripper_at",
    "send_motion",
    "message_at",
    "udp_address",
]

LEAD_IN_S = 2.0
"""Seconds the hand waits at the motion's first pose (the arm aligns to it meanwhile)."""
GRIPPER_PERIOD_S = 4.0
"""One close-and-open of the gripper value, seconds."""
DEFAULT_TO = f"udp://127.0.0.1:{DEFAULT_UDP_PORT}"


def gripper_at(t_s: float) -> float:
    """The gripper value sent at ``t_s``: 0 (open) during the lead-in, then closing and opening."""
    if t_s <= LEAD_IN_S:
        return 0.0
    return 0.5 - 0.5 * math.cos(2.0 * math.pi * (t_s - LEAD_IN_S) / GRIPPER_PERIOD_S)


def message_at(motion: Motion, t_s: float, seq: int) -> dict[str, Any]:
    """The pose message sent at ``t_s`` of a motion (with its lead-in): pose, gripper, seq."""
    pose = motion.pose_at(t_s)
    message = message_from_pose(pose)
    message["gripper"] = round(gripper_at(t_s), 4)
    message["seq"] = seq
    return message


def left_hand_of(message: dict[str, Any]) -> dict[str, Any]:
    """The left hand's message of a two-handed send: the right one mirrored (X negated).

    A two-arm rig's left arm takes it as it is (its solver mirrors it), so both arms move as
    mirror images of each other. The right hand's message gets ``"arm"`` too.
    """
    message["arm"] = "right"
    return message_from_pose(mirrored(pose_from_message(message), "left"))


def udp_address(spec: str) -> tuple[str, int]:
    """``udp://HOST:PORT`` as (host, port).

    Raises:
        UsageError: Not a ``udp://`` address with a host and a port 1–65535.
    """
    parts = urlsplit(spec)
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme != "udp" or not parts.hostname or not port or parts.path not in ("", "/"):
        raise UsageError(f"--to {spec!r}: expected udp://HOST:PORT, e.g. {DEFAULT_TO}")
    return parts.hostname, port


@dataclass(slots=True)
class SendReport:
    """What a run sent: messages, and how many found nobody listening (ICMP port unreachable).

    Attributes:
        sent: Poses sent, one per cycle (both hands' datagrams count once with ``two_arms``),
            refused ones included.
        refused: Cycles whose send was refused: nobody was listening on the address.
    """

    sent: int = 0
    refused: int = 0


def send_motion(
    motion: Motion,
    address: tuple[str, int],
    seconds: float,
    rate_hz: float = 50.0,
    *,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
    on_refused: Callable[[], None] | None = None,
    two_arms: bool = False,
) -> SendReport:
    """Send ``motion`` (with its lead-in) as pose datagrams for ``seconds`` at ``rate_hz``.

    A datagram that finds nobody listening is counted, not fatal: ``armik teleop`` may start
    after the sender. ``on_refused`` is told the first time. ``two_arms``: each pose goes out
    twice, for the right hand and mirrored for the left (`left_hand_of`), back to back.
    """
    report = SendReport()
    period = 1.0 / rate_hz
    with socket.socket(udp_family(address[0]), socket.SOCK_DGRAM) as sock:
        sock.connect(address)  # connected: a refusal from the loopback shows up on the next send
        start = clock()
        next_s = start
        while (now := clock()) - start < seconds:
            message = message_at(motion, now - start, report.sent)
            hands = [message, left_hand_of(message)] if two_arms else [message]
            try:
                for hand in hands:
                    sock.send(json.dumps(hand).encode("utf-8"))
            except ConnectionRefusedError:
                report.refused += 1
                if report.refused == 1 and on_refused is not None:
                    on_refused()
            report.sent += 1
            next_s += period
            sleep(max(0.0, min(next_s, start + seconds) - clock()))  # never past the run's end
    return report


SEND_TEST_EXAMPLE = f"""examples:
  armik sim --rig --link /tmp/dxl &                                 # a simulated rig
  armik teleop --port /tmp/dxl --source {DEFAULT_TO} &  # the bridge, listening
  armik send-test                                  # {LEAD_IN_S:g} s still, then a figure eight
  armik send-test --motion steering_wheel --seconds 20 --to udp://192.168.1.20:9870
"""


def add_send_test_command(commands: argparse._SubParsersAction[Any]) -> None:
    """Register ``armik send-test``."""
    parser = commands.add_parser(
        "send-test",
        help="stream a built-in motion as UDP pose messages to a running armik teleop",
        description="Send a built-in hand motion, one JSON pose message per datagram, to "
        f"`armik teleop --source udp://...` (default {DEFAULT_TO}): the live path without a "
        f"tracker. The hand waits {LEAD_IN_S:g} s at the motion's start, then moves; the "
        f"gripper value closes and opens every {GRIPPER_PERIOD_S:g} s.",
        epilog=SEND_TEST_EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--to", default=DEFAULT_TO, help="udp://HOST:PORT (default %(default)s)")
    parser.add_argument(
        "--seconds", type=float, default=30.0, help="how long to send (default %(default)g)"
    )
    parser.add_argument("--motion", choices=sorted(MOTIONS), default="figure8")
    parser.add_argument(
        "--rate", type=float, default=50.0, metavar="HZ", help="messages per second (default 50)"
    )
    parser.add_argument(
        "--two-arms",
        action="store_true",
        help='both hands: each message twice, "arm": "right" and mirrored "arm": "left"',
    )
    parser.set_defaults(run=_run_send_test)


def _say(stream: TextIO, line: str) -> None:
    stream.write(line + "\n")
    stream.flush()


def _run_send_test(args: argparse.Namespace) -> int:
    if not args.seconds > 0:
        raise UsageError("--seconds must be positive")
    if not 0 < args.rate <= 1000:
        raise UsageError("--rate must be within (0, 1000] Hz")
    address = udp_address(args.to)
    motion = with_lead_in(MOTIONS[args.motion], LEAD_IN_S)
    _say(
        sys.stdout,
        f"armik send-test: {args.motion} to {args.to} at {args.rate:g} Hz for {args.seconds:g} s "
        f"(the hand waits {LEAD_IN_S:g} s first)",
    )

    def refused() -> None:
        _say(
            sys.stderr,
            f"armik send-test: nothing listens on {args.to} yet (start `armik teleop --source "
            f"{args.to}`); still sending",
        )

    try:
        report = send_motion(
            motion, address, args.seconds, args.rate, on_refused=refused, two_arms=args.two_arms
        )
    except OSError as err:  # an address this host cannot send to
        raise UsageError(f"--to {args.to}: {err.strerror or err}") from err
    each = f" of each hand ({2 * report.sent} messages)" if args.two_arms else ""
    _say(sys.stdout, f"armik send-test: sent {report.sent} poses{each}")
    return EXIT_OK
