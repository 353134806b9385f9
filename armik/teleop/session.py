"""Composing a teleoperation session: rig file → bus → loop, and the simulated demo.

``run_session`` is what ``armik teleop`` and ``armik replay`` run on a real or simulated bus;
``run_demo`` starts the simulator on a pseudo-terminal in a child process and drives it through
the real dynamixel-sdk, exactly as a rig on a USB adapter would be driven.
"""

from __future__ import annotations

import dataclasses
import difflib
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from armik_hardware.bus import DynamixelBus
from armik_hardware.errors import BusError
from armik_hardware.rig import Rig
from armik_hardware.rig_toml import load_bus_rigs

from armik.config import BodyConfig, load_body, read_toml, shipped_config_path
from armik.errors import ConfigError
from armik.kinematics.body import ArmBody
from armik.kinematics.limits import JointLimits
from armik.kinematics.solver import warm_up
from armik.teleop.arm_routing import Binding
from armik.teleop.arms_setup import ArmSetup, arm_setups
from armik.teleop.bus_watch import session_bus_row, session_exit_error
from armik.teleop.filters import PoseFilter, PoseFilterParams
from armik.teleop.frozen_heap import heap_frozen
from armik.teleop.gripper import GripperCommand
from armik.teleop.loop import LoopStatus, LoopSummary, TeleopConfig, TeleopLoop
from armik.teleop.operator_map import OperatorMap
from armik.teleop.recording import RecordingWriter, session_config, tell_observer_end
from armik.teleop.sources import Clock, PoseSource


@dataclass(frozen=True, slots=True, eq=False)
class SessionSetup:
    """Everything a session needs from the rig file, parsed and validated.

    Attributes:
        rig: The servo side of the rig file (bus, servos), on ``port`` if one was given; a
            two-arm rig's first bus.
        rig_path: The rig file read (the shipped one when none was given).
        teleop: The ``[teleop]`` table; for two arms the session's (its rate; each arm has its
            own settings in ``arms``).
        operator_map: The ``[operator]`` mapping; for two arms the right arm's.
        filter_params: The ``[filter]`` settings; for two arms the right arm's.
        body: The shipped body file's link lengths and joint limits.
        raw: The whole rig file as parsed TOML (written into recordings).
        arms: A two-arm rig's arms (`armik.teleop.arms_setup`); empty for one arm.
        buses: A two-arm rig's buses, one `Rig` each (``rig`` is the first); empty for one arm.
    """

    rig: Rig
    rig_path: Path
    teleop: TeleopConfig
    operator_map: OperatorMap
    filter_params: PoseFilterParams
    body: BodyConfig
    raw: dict[str, Any]
    arms: tuple[ArmSetup, ...] = ()
    """A two-arm rig's arms (`armik.teleop.arms_setup`); empty for one arm."""
    buses: tuple[Rig, ...] = ()
    """A two-arm rig's buses, one `Rig` each (``rig`` is the first); empty for one arm."""


def load_setup(rig_path: str | Path | None = None, port: str | None = None) -> SessionSetup:
    """Read a rig file (default: shipped): servos, ``[teleop]``, ``[operator]``, ``[filter]``.

    A file with ``[arm.left]``/``[arm.right]`` is a two-arm rig: ``arms`` and ``buses`` are set.

    Raises:
        ConfigError: A bad armik-side table, or ``port`` for two arms on two buses. (Servo-side
            problems raise ``RigError``.)
    """
    path = Path(rig_path) if rig_path is not None else shipped_config_path("rig.toml")
    buses = load_bus_rigs(path)
    if port is not None:
        if len(buses) > 1:
            raise ConfigError(
                f"--port {port}: the arms of {path} are on two buses; set each [arm.X] port there",
                path=str(path),
            )
        buses = (buses[0].on_port(port),)
    rig = buses[0]
    raw = read_toml(path)
    _check_tables(raw, path)
    if "arm" in raw:
        arms = arm_setups(raw, buses, path)
        try:  # the session's [teleop]: its rate (each arm has its own settings)
            shared = TeleopConfig.from_table(raw.get("teleop", {}))
        except (TypeError, ValueError, ConfigError) as err:
            raise ConfigError(
                f"{path}: {err}", path=str(path), key=getattr(err, "key", None)
            ) from err
        right = arms[-1]
        return SessionSetup(rig, path, shared, right.operator_map, right.filter_params,
                            load_body(), raw, arms, buses)  # fmt: skip
    try:
        teleop = TeleopConfig.from_table(raw.get("teleop", {}))
        operator_map = OperatorMap.from_table(raw.get("operator", {}))
        filter_params = PoseFilterParams.from_table(raw.get("filter", {}))
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{path}: {err}", path=str(path)) from err
    except ConfigError as err:
        raise ConfigError(f"{path}: {err}", path=str(path), key=err.key) from err
    return SessionSetup(rig, path, teleop, operator_map, filter_params, load_body(), raw)


#: The tables of a rig file: the servo side's and armik's.
RIG_TABLES = ("bus", "torque", "servo", "gripper", "teleop", "operator", "filter", "safety", "arm")


def _check_tables(raw: dict[str, Any], path: Path) -> None:
    """A misspelt table (``[telop]``) would load silently with defaults: refuse it, naming it.

    Raises:
        ConfigError: A top-level table or key the rig file does not have.
    """
    for name in raw:
        if name not in RIG_TABLES:
            near = difflib.get_close_matches(name, RIG_TABLES, n=1)
            hint = f"; did you mean [{near[0]}]?" if near else f" (valid: {', '.join(RIG_TABLES)})"
            raise ConfigError(f"{path}: unknown table [{name}]{hint}", path=str(path), key=name)


def prepare_solver(body: ArmBody, limits: JointLimits, notice_after_s: float = 3.0) -> None:
    """Load the compiled IK loop now; say so on stderr if that takes a while.

    After an install numba compiles the loop once (about 10 s); later runs load it from its
    cache in about half a second (a second or more on a busy machine) and print nothing.
    """
    notice = threading.Timer(
        notice_after_s,
        lambda: sys.stderr.write(
            "armik: compiling the IK loop with numba (once after an install, about 10 s)\n"
        ),
    )
    notice.daemon = True
    notice.start()
    try:
        warm_up(body, limits)
    finally:
        notice.cancel()


def run_session(
    setup: SessionSetup,
    source: PoseSource | None,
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
    bindings: Sequence[Binding] = (),
) -> LoopSummary:
    """Connect, torque on without a jump, run the loop, and apply the torque policy on every exit.

    A two-arm rig (``setup.arms``) runs both arms in one cycle (`armik.teleop.two_arm_session`);
    ``bindings`` then adds sources bound to an arm to ``source`` (which may be None).

    ``lower_to_configure`` and ``notify`` are passed to `DynamixelBus`: servos found holding that
    need an EEPROM change are lowered to rest under control first, instead of the session refusing
    to start; ``notify`` hears what the exit path does with the arm (lowering it takes seconds).
    ``on_cycle`` observes every cycle's record (`TeleopLoop`), e.g. for a live view.

    Raises:
        BusError: The port, the servos or their configuration failed before the loop started.
    """
    if setup.arms:
        from armik.teleop.two_arm_session import TwoArmSetup, run_two_arm_session

        body = setup.body
        two = TwoArmSetup(setup.arms, setup.buses, body, setup.teleop, setup.rig_path, setup.raw,
                          lambda: prepare_solver(body.body, body.limits))  # fmt: skip
        return run_two_arm_session(
            two, [*([] if source is None else [Binding(source)]), *bindings],
            port_handler=port_handler, record=record, duration_s=duration_s, clock=clock,
            sleep=sleep, on_status=on_status, teleop=teleop,
            lower_to_configure=lower_to_configure, notify=notify, on_cycle=on_cycle,
        )  # fmt: skip
    if source is None or bindings:
        raise ConfigError(f"{setup.rig_path} has one arm: give it one source, not bound to an arm")
    loop_config = teleop or setup.teleop
    loop_config.check_bus_watchdog(setup.rig.bus.watchdog_timeout_s)
    recorder = None
    if record is not None:
        recorder = RecordingWriter(
            record,
            rig_name=setup.rig_path.stem,
            rig_path=str(setup.rig_path.resolve()),  # a viewer finds it from any folder
            config=session_config(setup.raw, loop_config.rate_hz, setup.teleop.rate_hz),
        )
    summary: LoopSummary | None = None
    error: BaseException | None = None  # what escaped the loop, for the recording's end line
    try:
        # Before the servos' watchdog runs: the first solve may compile the IK loop.
        prepare_solver(setup.body.body, setup.body.limits)
        bus = DynamixelBus(
            setup.rig,
            port_handler=port_handler,
            sleep=sleep,
            lower_to_configure=lower_to_configure,
            notify=notify,
        )
        # Frozen before the bus connects, unfrozen after its exit path has put the arm down.
        with heap_frozen(), bus:  # connects once: port, IDs and models, configuration
            bus.torque_on()
            loop = TeleopLoop(
                source,
                bus,
                body=setup.body.body,
                limits=setup.body.limits,
                config=loop_config,
                operator_map=setup.operator_map,
                pose_filter=PoseFilter(setup.filter_params),
                clock=clock,
                sleep=sleep,
                recorder=recorder,
                on_status=on_status,
                joint_ranges={s.joint: (s.min_rad, s.max_rad) for s in setup.rig.servos},
                on_cycle=on_cycle,
                gripper=GripperCommand.for_rig(setup.rig),
            )
            summary = loop.run(duration_s)
            summary.bus = session_bus_row(bus.health(), summary)
            summary.telemetry = bus.telemetry.summary_rows()
    except BaseException as err:
        error = err
        raised = session_exit_error(summary, err)
        if raised is err:
            raise
        if raised is not None:
            raise raised from err
    finally:
        source.close()
        if recorder is not None:
            recorder.finish(summary, error)
        tell_observer_end(on_cycle, summary, error)
    assert summary is not None  # narrowing: every other path raised
    return summary


def run_demo(
    source: PoseSource | None,
    *,
    duration_s: float | None,
    record: str | Path | None,
    on_status: Callable[[LoopStatus], None] | None = None,
    rig_path: str | Path | None = None,
    notify: Callable[[str], object] | None = None,
    on_cycle: Callable[[Mapping[str, Any]], None] | None = None,
    bindings: Sequence[Binding] = (),
) -> tuple[LoopSummary, SessionSetup, str]:
    """The main job: the default rig simulated on a pseudo-terminal, driven by a motion.

    The simulator runs in a child process, as a real rig's servos run on their own hardware:
    in this process it would compete with the loop for the GIL and cost deadlines.

    Returns:
        The loop summary, the setup used, and the pty device path the SDK talked to.
    """
    from armik_hardware.sim.process import SimulatorProcess

    setup = load_setup(rig_path)
    with SimulatorProcess(setup.rig_path, baud=setup.rig.bus.baud) as simulator:
        device = simulator.device_path
        on_pty = dataclasses.replace(
            setup,
            rig=setup.rig.on_port(device),
            buses=tuple(rig.on_port(device) for rig in setup.buses),
        )
        try:
            summary = run_session(
                on_pty,
                source,
                record=record,
                duration_s=duration_s,
                on_status=on_status,
                notify=notify,
                on_cycle=on_cycle,
                bindings=bindings,
            )
        except BusError as err:
            ended = simulator.ended()
            if ended is None:
                raise
            raise BusError(_simulator_stopped(ended)) from err
        if summary.fault is not None:
            ended = simulator.ended()
            if ended is not None:
                summary.fault = _simulator_stopped(ended)
    return summary, on_pty, device


def _simulator_stopped(how: str) -> str:
    """The demo's fault as what it is (whatever the bus made of it: a lost port, silence)."""
    return f"the simulated rig stopped ({how}): the bus is gone, no servo can answer"
