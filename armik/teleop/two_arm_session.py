"""A two-arm session: connect every bus, torque on, run both arms, the torque policy on exit.

What `armik.teleop.session.run_session` does for one arm, for a rig with ``[arm.left]`` and
``[arm.right]``: one `DynamixelBus` per bus (one, or one per arm), entered together, so that
on every exit — the end, Ctrl-C, SIGTERM, a servo fault on either arm — each bus applies the
rig's torque policy to its healthy servos: a fault on one arm takes both arms to the policy
(rest, hold or off), and the faulty servo is left as it is.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from armik_hardware.bus import DynamixelBus
from armik_hardware.errors import BusError
from armik_hardware.rig import Rig

from armik.config import BodyConfig
from armik.errors import ConfigError
from armik.teleop.arm_routing import ArmRouter, Binding
from armik.teleop.arms_setup import ArmSetup
from armik.teleop.bus_watch import session_bus_row, session_exit_error
from armik.teleop.filters import PoseFilter
from armik.teleop.frozen_heap import heap_frozen
from armik.teleop.gripper import GripperCommand
from armik.teleop.loop import LoopStatus, LoopSummary, TeleopConfig, TeleopLoop
from armik.teleop.recording import RecordingWriter, session_config, tell_observer_end
from armik.teleop.sources import Clock
from armik.teleop.two_arm_loop import ArmBusView, TwoArmLoop

__all__ = ["TwoArmSetup", "run_two_arm_session"]

logger = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True, slots=True, eq=False)
class TwoArmSetup:
    """What a two-arm session needs of ``armik.teleop.session.SessionSetup``.

    Attributes:
        arms: The arms, left first.
        buses: One rig per bus.
        body: The arm model (both arms share it).
        teleop: The session's loop settings (its ``rate_hz`` drives both arms).
        rig_path: The rig file, for messages and the recording's header.
        raw: The parsed rig file, for the recording's header.
        prepare: Loads the compiled IK loop (before any servo's watchdog runs).
    """

    arms: tuple[ArmSetup, ...]
    buses: tuple[Rig, ...]
    body: BodyConfig
    teleop: TeleopConfig
    rig_path: Path
    raw: dict[str, Any]
    prepare: Callable[[], None]


def run_two_arm_session(
    setup: TwoArmSetup,
    bindings: Sequence[Binding],
    *,
    port_handler: Any = None,
    record: str | Path | None = None,
    duration_s: float | None = None,
    clock: Clock = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
    on_status: Callable[[LoopStatus], None] | None = None,
    teleop: TeleopConfig | None = None,
    lower_to_configure: bool = False,
    notify: Callable[[str], object] | None = None,
    on_cycle: Callable[[Mapping[str, Any]], None] | None = None,
) -> LoopSummary:
    """Run both arms of ``setup`` (module docstring); the arguments are `run_session`'s.

    ``port_handler`` may be one handler (one bus) or a dict port → handler. ``teleop`` gives
    the rate (each arm keeps its own settings); ``on_cycle`` observes both arms' records, each
    cycle the left arm's then the right arm's, each naming its arm (``"arm": "left"``).

    Raises:
        BusError: A port, the servos or their configuration failed before the loop started.
        ConfigError: No source, a source bound to an arm the rig lacks, or a rate too slow
            for the bus watchdog.
    """
    session_teleop = teleop or setup.teleop
    rate_hz = session_teleop.rate_hz
    for rig in setup.buses:
        session_teleop.check_bus_watchdog(rig.bus.watchdog_timeout_s)
    if not bindings:
        raise ConfigError("a two-arm session needs a pose source")
    try:
        router = ArmRouter(bindings, [a.arm for a in setup.arms])
    except ValueError as err:
        raise ConfigError(f"{setup.rig_path}: {err}") from err
    recorder = None
    if record is not None:
        recorder = RecordingWriter(
            record,
            rig_name=setup.rig_path.stem,
            rig_path=str(setup.rig_path.resolve()),  # a viewer finds it from any folder
            config=session_config(setup.raw, rate_hz, setup.teleop.rate_hz),
        )
    summary: LoopSummary | None = None
    error: BaseException | None = None  # what escaped the loop, for the recording's end line
    try:
        setup.prepare()
        with contextlib.ExitStack() as stack:
            stack.enter_context(heap_frozen())  # unfrozen after every bus's exit path
            buses = []
            for rig in setup.buses:  # each bus applies the torque policy when the stack unwinds
                handler = (
                    port_handler.get(rig.bus.port)
                    if isinstance(port_handler, dict)
                    else port_handler
                )
                bus = DynamixelBus(
                    rig,
                    port_handler=handler,
                    sleep=sleep,
                    lower_to_configure=lower_to_configure,
                    notify=notify,
                )
                buses.append(stack.enter_context(bus))
            for bus in buses:
                bus.torque_on()
            loops = [
                TeleopLoop(
                    router.feed(arm.arm),
                    ArmBusView(buses[arm.bus], arm.arm),
                    body=setup.body.body,
                    limits=setup.body.limits,
                    config=dataclasses.replace(arm.teleop, rate_hz=rate_hz),
                    operator_map=arm.operator_map,
                    pose_filter=PoseFilter(arm.filter_params),
                    clock=clock,
                    sleep=sleep,
                    recorder=recorder,
                    joint_ranges={s.joint: (s.min_rad, s.max_rad) for s in arm.rig.servos},
                    on_cycle=on_cycle,
                    gripper=GripperCommand.for_rig(arm.rig),
                    arm=arm.arm,
                )
                for arm in setup.arms
            ]
            two = TwoArmLoop(loops, buses, router, clock=clock, sleep=sleep, on_status=on_status)
            summary = two.run(duration_s)
            health = {}
            for bus in buses:
                health.update(bus.health())
            summary.bus = session_bus_row(health, summary)
            summary.telemetry = _telemetry_rows(buses)
            _close_each(buses)
    except BaseException as err:
        error = err
        raised = session_exit_error(summary, err)
        if raised is err:
            raise
        if raised is not None:
            raise raised from err
    finally:
        router.close()
        if recorder is not None:
            recorder.finish(summary, error)
        tell_observer_end(on_cycle, summary, error)
    assert summary is not None  # narrowing: every other path raised
    return summary


def _close_each(buses: Sequence[DynamixelBus]) -> None:
    """Apply every bus's torque policy, the last bus first (as their stack unwinds).

    Left to the stack, a bus whose policy failed was the error the other bus's exit saw, and
    that bus's own failure went to the log only, not to the summary's ``after the stop`` row.

    Raises:
        BusError: One bus's policy failed (its own error), or several (one error naming the
            arms of each).
    """
    failed: list[tuple[DynamixelBus, BusError]] = []
    for bus in reversed(buses):
        try:
            bus.close()  # the stack's exit then has nothing left to do but restore the guard
        except BusError as err:
            # Said now: a stop signal during the next bus's lowering would carry it away unsaid.
            logger.error("the %s arm's bus: %s", " and ".join(bus.rig.arms), err)
            failed.append((bus, err))
    if len(failed) == 1:
        raise failed[0][1]
    if failed:
        raise BusError(
            "; ".join(f"{' and '.join(bus.rig.arms)} arm: {err}" for bus, err in failed)
        ) from failed[0][1]


def _telemetry_rows(buses: Sequence[DynamixelBus]) -> tuple[tuple[str, str], ...]:
    """Every bus's telemetry rows; with two buses, each row names its bus's arm.

    A two-adapter summary had printed "input voltage (V)" and "telemetry warnings" twice,
    nothing saying which bus each was.
    """
    rows: list[tuple[str, str]] = []
    for bus in buses:
        arms = " and ".join(bus.rig.arms)
        for key, value in bus.telemetry.summary_rows():
            rows.append((f"{key}, {arms} arm's bus" if len(buses) > 1 else key, value))
    return tuple(rows)
