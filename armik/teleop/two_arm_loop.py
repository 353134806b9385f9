"""Two arms in one cycle: one `TeleopLoop` state machine per arm, one Sync Write per bus.

Each cycle: route the input (`armik.teleop.arm_routing`) → each arm takes its pose and steps its
own state machine (mapping, filter, clutch, watchdog, target limiter, its own IK `Solver` with its
``side``, gripper) → every arm's goals go out in **one Sync Write per bus** → one Sync Read per
bus → each arm's record and the status line. A servo fault on either arm is a FAULT of the
session: both arms stop following, and the buses' exit path applies the torque policy to every
healthy servo of both arms (a shared bus treats both arms' servos as one set; with one bus per
arm, each bus applies it to its own).

The servos of a two-arm rig are named ``ARM.NAME`` on the bus (`armik_hardware.rig.ARMS`); an
arm's loop sees its own servos under their one-arm names through an `ArmBusView`.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from armik_hardware.errors import ServoFault
from armik_hardware.health import ServoHealthSnapshot
from armik_hardware.mapping import JointCommandResult
from armik_hardware.rig import arm_of
from armik_hardware.servo_bus import PresentState, ServoBus

from armik.teleop.arm_routing import ArmRouter
from armik.teleop.bus_watch import BusWatch, DeadlineWatch
from armik.teleop.loop import LoopState, LoopStatus, LoopSummary, TeleopLoop
from armik.teleop.sources import Clock
from armik.teleop.states import fault_stop_reason, stop_signal_name

__all__ = ["ArmBusView", "TwoArmLoop", "session_state"]

logger = logging.getLogger(__name__)


class ArmBusView:
    """One arm's servos on a shared bus, under their one-arm names (a `ServoBus` for its loop).

    Args:
        bus: The bus carrying this arm's servos (and perhaps the other arm's).
        arm: ``"left"`` or ``"right"``.
    """

    def __init__(self, bus: ServoBus, arm: str) -> None:
        self.bus, self.arm = bus, arm
        self.names = {n: arm_of(n)[1] for n in bus.joints if arm_of(n)[0] == arm}

    @property
    def joints(self) -> tuple[str, ...]:
        """This arm's servo names (one-arm names), in rig order."""
        return tuple(self.names.values())

    def on_bus(self, goals: Mapping[str, float]) -> dict[str, float]:
        """Goals under this arm's one-arm names, renamed as the bus knows them."""
        return {f"{self.arm}.{name}": value for name, value in goals.items()}

    def own(self, by_bus_name: Mapping[str, Any]) -> dict[str, Any]:
        """The entries of this arm's servos, under their one-arm names."""
        return {self.names[n]: v for n, v in by_bus_name.items() if n in self.names}

    def present_of(self, state: PresentState) -> PresentState:
        """This arm's part of a reading."""
        return PresentState(
            state.t_s,
            self.own(state.positions_rad),
            self.own(state.ticks),
            self.own(state.velocities_rad_s),
            tuple(self.names[n] for n in state.stale if n in self.names),
        )

    def connect(self) -> None:
        """The shared bus is connected by the session."""

    def torque_on(self) -> None:
        """Torque is turned on by the session, bus by bus."""

    def write_goals(
        self, goals_rad: Mapping[str, float], dt_s: float | None = None
    ) -> dict[str, JointCommandResult]:
        """Write this arm's goals alone (the two-arm loop writes both arms at once instead)."""
        return self.own(self.bus.write_goals(self.on_bus(goals_rad), dt_s))

    def read_present(self) -> PresentState:
        """Read the bus; this arm's part."""
        return self.present_of(self.bus.read_present())

    def health(self) -> dict[str, ServoHealthSnapshot]:
        """This arm's servos' counters."""
        return self.own(self.bus.health())

    def close(self) -> None:
        """The session closes the shared bus."""


_PROGRESS = (
    LoopState.FAULT,
    LoopState.STOPPED,
    LoopState.IDLE,
    LoopState.ALIGNING,
    LoopState.HOLD,
    LoopState.ENGAGED,
)


def session_state(states: Sequence[LoopState]) -> LoopState:
    """The session's state from its arms': the least advanced (ENGAGED only if every arm is)."""
    return min(states, key=_PROGRESS.index)


class TwoArmLoop:
    """Both arms of a rig in one cycle (module docstring).

    Args:
        arms: One loop per arm, each built on an `ArmBusView` and polling its router feed, with
            ``arm`` set; they share the rate (the first arm's ``config.rate_hz``).
        buses: Every bus the arms' servos are on (one, or one per arm).
        router: Routes the input to the arms; ``route`` is called once per cycle.
        clock: Monotonic seconds; ``sleep`` waits (inject both in tests).
        on_status: Called with the session's status every cycle (`LoopStatus.arms` per arm).
    """

    def __init__(
        self,
        arms: Sequence[TeleopLoop],
        buses: Sequence[ServoBus],
        router: ArmRouter,
        *,
        clock: Clock = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        on_status: Callable[[LoopStatus], None] | None = None,
    ) -> None:
        self.arms, self.buses, self.router = tuple(arms), tuple(buses), router
        self.clock, self.sleep, self.on_status = clock, sleep, on_status
        self.views: list[ArmBusView] = []
        for loop in self.arms:
            assert isinstance(loop.bus, ArmBusView) and loop.arm == loop.bus.arm
            self.views.append(loop.bus)
        self.period_s = self.arms[0].config.period_s
        self.summary = LoopSummary()
        self._bus_watch = BusWatch()
        self._deadlines = DeadlineWatch()
        self._clamped: dict[str, tuple[str, ...]] = {}

    def _read(self) -> list[PresentState]:
        return [bus.read_present() for bus in self.buses]

    def _arm_part(self, view: ArmBusView, per_bus: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
        part: dict[str, Any] = {}
        for entries in per_bus:
            part.update(view.own(entries))
        return part

    def _present_for(self, view: ArmBusView, states: Sequence[PresentState]) -> PresentState:
        bus = next(i for i, b in enumerate(self.buses) if b is view.bus)
        return view.present_of(states[bus])

    def run(self, duration_s: float | None = None) -> LoopSummary:
        """Run until every arm's input ends, ``duration_s`` passes, a signal, or a servo fault.

        Returns:
            The session's summary; ``summary.arms`` holds each arm's (states, holds, IK, clamps,
            poses routed to it).
        """
        summary = self.summary
        period = self.period_s
        start = self.clock()
        present = self._read()
        for loop, view in zip(self.arms, self.views, strict=True):
            loop.start_from(self._present_for(view, present))
        next_deadline = start + period
        try:
            while True:
                t0 = self.clock()
                if duration_s is not None and t0 - start >= duration_s:
                    summary.stop_reason = f"ran {duration_s:g} s"
                    break
                self.router.route()
                targets = []
                for loop in self.arms:  # each arm: its pose, mapped, filtered, clutched
                    loop._arrived_s, loop._gripper_value = None, None
                    targets.append(loop._take_input(t0))
                t_input = self.clock()
                steps = []
                for loop, target in zip(self.arms, targets, strict=True):
                    steps.append((target, loop._step(t0, target)))  # the arm's IK
                t1 = self.clock()
                goals: dict[str, float] = {}
                for loop, view in zip(self.arms, self.views, strict=True):
                    goals.update(view.on_bus(loop._cycle_goals()))
                sent = [
                    bus.write_goals({n: g for n, g in goals.items() if n in bus.joints}, period)
                    for bus in self.buses
                ]
                t2 = self.clock()
                present = self._read()
                t3 = self.clock()
                summary.stats.add(
                    t0, input=t_input - t0, ik=t1 - t_input, write=t2 - t1, read=t3 - t2
                )
                if any(loop.solved for loop in self.arms):
                    summary.stats.solving.append(t1 - t_input)
                summary.cycles += 1
                times = (t0, t_input, t1, t2, t3)
                for loop, view, (target, result) in zip(self.arms, self.views, steps, strict=True):
                    self._after_write(loop, view, target, result, sent, present, times, start)
                self._report(present)
                if self._exhausted():
                    summary.stop_reason = "end of input"
                    break
                next_deadline, missed = self._deadlines.pace(
                    self.clock, self.sleep, next_deadline, period
                )
                summary.deadline_misses += missed
            self._enter_all(LoopState.STOPPED, summary.stop_reason)
        except ServoFault as fault:
            self._enter_all(LoopState.FAULT, f"{fault} (the session stops: both arms)")
            summary.fault = str(fault)
            summary.stop_reason = fault_stop_reason(fault)
        except (KeyboardInterrupt, SystemExit) as stop:
            self._enter_all(LoopState.STOPPED, "interrupted")
            summary.stop_reason = stop_signal_name(stop)
        finally:
            summary.duration_s = self.clock() - start
            summary.final_state = session_state([loop.state for loop in self.arms])
            dropped = sum(loop.summary.source_dropped for loop in self.arms)
            summary.take_source_stats(self.router.stats(), dropped)
            late = sum(loop.summary.source_out_of_order for loop in self.arms)
            summary.source_out_of_order = late
            for loop in self.arms:
                arm = loop.summary
                arm.cycles, arm.duration_s = summary.cycles, summary.duration_s
                arm.final_state, arm.stop_reason, arm.fault = (
                    loop.state,
                    summary.stop_reason,
                    summary.fault,
                )
                arm.source_received = self.router.routed[loop.arm or ""]
                summary.arms[loop.arm or ""] = arm
                summary.stats.intervals.extend(arm.stats.intervals)  # both arms' inputs, pooled
                summary.stats.merge_ages(arm.stats)  # each against its own clock
        return summary

    def _after_write(
        self,
        loop: TeleopLoop,
        view: ArmBusView,
        target: Any,
        result: Any,
        sent: Sequence[Mapping[str, JointCommandResult]],
        present: Sequence[PresentState],
        times: tuple[float, float, float, float, float],
        start: float,
    ) -> None:
        """One arm's bookkeeping after the cycle's write and read: clamps, states, its record."""
        arm = loop.summary
        own_sent = self._arm_part(view, sent)
        loop.note_sent(own_sent)
        clamped = tuple(j for j, command in own_sent.items() if command.clamps)
        for joint in clamped:
            arm.clamps[joint] = arm.clamps.get(joint, 0) + 1
        self._clamped[loop.arm or ""] = clamped
        if target is not None and result is not None and loop._arrived_s is not None:
            self.summary.stats.add_latency(times[3] - loop._arrived_s)
            arm.stats.add_latency(times[3] - loop._arrived_s)
        arm.state_cycles[loop.state.value] = arm.state_cycles.get(loop.state.value, 0) + 1
        loop._record(
            times[0] - start, target, result, own_sent, self._present_for(view, present), times
        )

    def _exhausted(self) -> bool:
        return all(
            loop.source.exhausted and loop.state is not LoopState.ALIGNING for loop in self.arms
        )

    def _enter_all(self, state: LoopState, reason: str) -> None:
        for loop in self.arms:
            loop._enter(state, reason)

    def _report(self, present: Sequence[PresentState]) -> None:
        if self.on_status is None:
            return
        health: dict[str, ServoHealthSnapshot] = {}
        for bus in self.buses:
            health.update(bus.health())
        bus_text = self._bus_watch.update(self.clock(), health)
        telemetry = [getattr(p, "telemetry", None) for p in present]
        per_arm = tuple(
            (
                loop.arm or "",
                LoopStatus(
                    loop.state,
                    loop.reason,
                    0.0,
                    0.0,
                    self._clamped.get(loop.arm or "", ()),
                    True,
                    0,
                ),  # fmt: skip
            )
            for loop in self.arms
        )
        self.on_status(
            LoopStatus(
                session_state([loop.state for loop in self.arms]),
                "; ".join(f"{arm}: {s.reason}" for arm, s in per_arm),
                self.summary.stats.recent_rate_hz(),
                self._latency_ms(),
                (),
                bus_text == "bus OK",
                self.summary.cycles,
                bus_text,
                "; ".join(t.status_text() for t in telemetry if t is not None),
                arms=per_arm,
            )
        )

    def _latency_ms(self) -> float:
        latencies = self.summary.stats.latencies
        return latencies[-1] * 1e3 if latencies else 0.0
