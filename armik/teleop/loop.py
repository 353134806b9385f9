"""The real-time teleoperation loop: hand poses in, human-like joint commands out.

Each cycle, at a fixed rate: poll the pose source → map operator to body → filter → clutch →
limit the target's speed → warm-started behavioural IK from the current posture → one sync write
of the goals (clamped and rate-limited by the hardware layer) → one sync read of the present
positions → record → status. States (the same names in logs, status and recordings)::

    IDLE → ALIGNING → ENGAGED ⇄ HOLD → STOPPED / FAULT

* IDLE: torque on, holding where the arm was; waiting for the first usable pose.
* ALIGNING: a smooth joint move from the measured posture to the first commanded one.
* ENGAGED: following the operator.
* HOLD: stopped where the bus last commanded the arm — stale input (watchdog), dead-man
  released, or the IK did not converge; the status says which.
* STOPPED: end of input, Ctrl-C, SIGTERM or SIGHUP. FAULT: a servo fault (the caller applies the
  torque policy and exits 1 naming the servo).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any

from armik_hardware.errors import ServoFault
from armik_hardware.rig import GRIPPER
from armik_hardware.servo_bus import PresentState, ServoBus

from armik.config import load_swivel_prior
from armik.errors import InputError
from armik.kinematics.body import ArmBody
from armik.kinematics.limits import JointLimits
from armik.kinematics.posture import (
    ArmPosture,
    joints_from_posture,
    posture_from_joints,
)
from armik.kinematics.solve_steps import points_for_side
from armik.kinematics.solver import HandTarget, IKResult, Solver
from armik.kinematics.target import checked_elbow_hint
from armik.kinematics.wang_parameters import WangParameters
from armik.teleop.bus_watch import BusWatch, DeadlineWatch
from armik.teleop.filters import PoseFilter
from armik.teleop.gripper import GripperCommand
from armik.teleop.operator_map import Clutch, OperatorMap
from armik.teleop.ordering import ArrivalOrder
from armik.teleop.pose import ARM_NAMES, HandPose, message_from_pose
from armik.teleop.recording import RecordingWriter
from armik.teleop.safety import AlignmentMove, RefusedFirstPose, TargetLimiter, Watchdog
from armik.teleop.source_base import keep_newest_per_arm
from armik.teleop.sources import Clock, PoseSource
from armik.teleop.states import LoopState as LoopState
from armik.teleop.states import LoopStatus as LoopStatus
from armik.teleop.states import LoopSummary as LoopSummary
from armik.teleop.states import TeleopConfig as TeleopConfig
from armik.teleop.states import fault_stop_reason, stop_signal_name

logger = logging.getLogger(__name__)


MAX_STREAM_TARGET_M = 2.0
"""A hand target farther than this from the shoulder, or than `MAX_STREAM_TARGET_REACHES` times
the arm's reach if that is more (after the mapping and the clutch), is a unit or mapping mistake,
not a reach: dropped like a malformed pose, so the arm holds instead of stretching towards it at
full hand speed."""
MAX_STREAM_TARGET_REACHES = 3.0

HINT_STEP_RAD = math.radians(1.5)
"""How far the elbow may swivel towards a tracked elbow per cycle (150°/s at 100 Hz)."""


class TeleopLoop:
    """One teleoperation session on a connected bus with torque on (see module docstring).

    Args:
        source: Where operator poses come from.
        bus: A connected servo bus with torque on (the caller owns its lifetime and policy).
        body: Segment lengths of the arm model.
        limits: Human joint limits.
        config: Loop settings.
        operator_map: Operator → body mapping (identity by default).
        pose_filter: Filter on the mapped poses (a pass-through when disabled).
        clock: Monotonic seconds; ``sleep`` waits (inject both in tests).
        recorder: Where each cycle is written (optional).
        on_status: Called with the status every cycle (the CLI throttles its printing).
        joint_ranges: Each rig joint's (min, max), radians: an IK answer outside them is not
            commanded (the servo clamp would put the hand somewhere else) — the loop holds.
        on_cycle: Observer called with each cycle's record (the dict a recording line holds,
            before JSON conversion) after it is recorded, e.g. a live viewer. It runs inside
            the cycle, so it must be quick and must not raise.
        gripper: The command of the rig's gripper servo (`armik.teleop.gripper`), if it has
            one: a pose's ``gripper`` value moves it while ENGAGED; otherwise it holds.
        arm: Which arm of a two-arm rig this loop drives (`armik.teleop.two_arm_loop`), recorded in
            each cycle's record; None for a one-arm rig.
    """

    def __init__(
        self,
        source: PoseSource,
        bus: ServoBus,
        *,
        body: ArmBody,
        limits: JointLimits,
        config: TeleopConfig | None = None,
        operator_map: OperatorMap | None = None,
        pose_filter: PoseFilter | None = None,
        clock: Clock = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        recorder: RecordingWriter | None = None,
        on_status: Callable[[LoopStatus], None] | None = None,
        joint_ranges: Mapping[str, tuple[float, float]] | None = None,
        on_cycle: Callable[[Mapping[str, Any]], None] | None = None,
        gripper: GripperCommand | None = None,
        arm: str | None = None,
    ) -> None:
        self.source, self.bus, self.body, self.limits = source, bus, body, limits
        self.arm = arm
        self.gripper = gripper
        self._gripper_value: float | None = None  # the value of the pose polled this cycle
        self.config = config or TeleopConfig()
        self.operator_map = operator_map or OperatorMap()
        self.pose_filter = pose_filter or PoseFilter()
        self.clock, self.sleep = clock, sleep
        keep_newest_per_arm(source)  # a stream of both hands still feeds this arm every cycle
        self.recorder, self.on_status = recorder, on_status
        self.on_cycle = on_cycle
        self.clutch = Clutch()
        self.limiter = TargetLimiter(
            self.config.max_hand_speed_m_s, self.config.max_hand_turn_rad_s
        )
        self.watchdog = Watchdog(self.config.stale_timeout_s)
        self.params = replace(WangParameters(), impose_comfort=False)
        # Each cycle's solve starts from the last accepted posture, usually the last answer.
        self._stream = Solver(
            body,
            limits,
            method=self.config.method,  # type: ignore[arg-type]
            side=self.config.side,  # type: ignore[arg-type]
            params=self.params,
            prior=load_swivel_prior() if self.config.method == "human" else None,
        )
        self.state = LoopState.IDLE
        self.reason = "waiting for the first pose"
        self.summary = LoopSummary()
        self._bus_watch = BusWatch()
        self._order = ArrivalOrder()  # the sender's numbers of the last pose followed
        self._max_target_m = max(MAX_STREAM_TARGET_M, MAX_STREAM_TARGET_REACHES * body.reach_m)
        self._arrived_s: float | None = None
        self._deadlines = DeadlineWatch()
        self._posture: ArmPosture | None = None  # last good commanded posture
        self._goals: dict[str, float] = {}
        self._sent_rad: dict[str, float] = {}  # what the bus last sent: a HOLD stops there
        self._alignment: AlignmentMove | None = None
        self._refused: RefusedFirstPose | None = None
        self._align_started_s = 0.0
        self._align_again = False  # the move to the first pose was stopped: the next pose re-plans
        self._body_target: HandPose | None = None
        self._raw_pose: HandPose | None = None  # the pose polled this cycle, for the recording
        self._released = False  # the last pose had the dead-man switch released
        self.solved = False  # this cycle's ``_step`` ran the IK (not a wait, a move or a replay)
        self._hints_dropped = 0  # elbow hints too far from the shoulder, once mapped (logged once)
        self._last_drop: tuple[float, str] | None = None  # when and what was last dropped
        self._source_dropped_seen = 0  # the source's drop count when a stale hold last read it
        self.joint_ranges: dict[str, tuple[float, float]] = dict(joint_ranges or {})

    # --- state ------------------------------------------------------------------------------

    def _enter(self, state: LoopState, reason: str) -> None:
        if state is not self.state or reason != self.reason:
            if state is LoopState.HOLD:
                self.summary.hold_reasons[reason] = self.summary.hold_reasons.get(reason, 0) + 1
            logger.info("%s → %s (%s)", self.state.value, state.value, reason)
        self.state, self.reason = state, reason

    def _present_posture(self, positions: Mapping[str, float]) -> ArmPosture:
        joints = {j: v for j, v in positions.items() if math.isfinite(v)}
        return posture_from_joints(joints)

    def _solve(self, target: HandPose, start: ArmPosture, params: WangParameters) -> IKResult:
        """A one-off solve (the first pose) with the stream's settings but ``params``."""
        first = Solver(
            self.body, self.limits, method=self._stream.method, side=self._stream.side,
            params=params, posture=start, prior=self._stream.prior, prior_step_rad=None,
        )  # fmt: skip
        return first.solve(HandTarget(target.position_m, target.R_body_hand))

    # --- one cycle --------------------------------------------------------------------------

    def _poll_own_arm(self) -> HandPose | None:
        """The newest pose for this rig's arm; the other arm's (a stream of both hands) dropped.

        The source keeps each arm's newest pose (``keep_newest_per_arm``), so the other hand's
        pose is handed out beside this one's instead of superseding it.
        """
        for _ in ARM_NAMES:
            pose = self.source.poll()
            if pose is None or pose.arm in (None, self.config.side):
                return pose
            self._drop(
                f"poses for the {pose.arm} arm",
                f"dropped a pose for the {pose.arm} arm: this rig's arm is {self.config.side}",
            )
        return None

    def _drop(self, kind: str, message: str) -> None:
        """Count and log (once) a pose the loop cannot use; ``kind`` names it in a stale hold."""
        self.summary.source_dropped += 1
        self._note_unused(self.summary.source_dropped, kind, message, self.clock())

    def _skip_late(self, now: float, pose: HandPose) -> None:
        """Count and log (once) a pose older than one already followed (`ArrivalOrder`)."""
        self.summary.source_out_of_order += 1
        order = f"seq {pose.seq}" if pose.seq is not None else f"t {pose.t_s:g} s"
        self._note_unused(self.summary.source_out_of_order, "poses out of order",
                          f"skipped a pose that arrived after a newer one ({order}; further ones "
                          "are counted)", now)  # fmt: skip

    def _note_unused(self, count: int, kind: str, message: str, at_s: float) -> None:
        """Log the first unused pose of a counter as a warning, the later ones at debug level.

        ``kind`` names them in a stale hold while they are all that comes (``_stale_reason``).
        """
        logger.log(logging.WARNING if count == 1 else logging.DEBUG, "%s", message)
        self._last_drop = (at_s, kind)

    def _target_while_fresh(self, now: float) -> HandPose | None:
        """The last target while the input is fresh (a cycle that took no new pose), else None."""
        return self._body_target if not self.watchdog.stale(now) else None

    def _stale_reason(self, now: float) -> str:
        """Why the input is stale: no pose came, or only ones that could not be used."""
        dropped = self.source.stats().dropped
        if dropped > self._source_dropped_seen:  # the source dropped messages it could not use
            self._source_dropped_seen = dropped
            self._last_drop = (now, getattr(self.source, "drop_kind", "malformed messages"))
        if self._last_drop is not None and now - self._last_drop[0] <= self.watchdog.timeout_s:
            return f"stale input: only {self._last_drop[1]} came"
        return "stale input"

    def _take_input(self, now: float) -> HandPose | None:
        """Poll, map, filter, clutch; the body-frame target while engaged, else None.

        A pose that the mapping or the filter cannot turn into a target (an input error) is
        dropped like a malformed message: counted, logged once, never the end of the session.
        """
        pose = self._poll_own_arm()
        if pose is None:
            return self._target_while_fresh(now)
        if self._order.is_late(pose, self.watchdog.stale(now)):
            self._skip_late(now, pose)
            return self._body_target
        age = now - pose.received_s if pose.received_s is not None else 0.0
        if age > self.watchdog.timeout_s:
            # Queued while nothing read it (the loop starting, a long stall): where the operator's
            # hand was then, not where it is; following it would move the arm to a stale pose.
            self._drop("poses that arrived late", f"dropped a pose that arrived {age:.2f} s "
                       "before it was read")  # fmt: skip
            return self._target_while_fresh(now)
        try:
            mapped = self.operator_map.apply(pose)
            if pose.enabled:
                target = self.clutch.update(self.pose_filter.filter(mapped))
            else:
                # Released: the clutch holds, and the filter forgets, so poses sent while released
                # (or the hand's travel during them) never leak into the next engagement.
                self.pose_filter.reset()
                target = self.clutch.update(mapped)
        except InputError as err:
            self._drop("poses the mapping could not use", f"dropped a pose the mapping could "
                       f"not use: {err}")  # fmt: skip
            return self._target_while_fresh(now)
        far = None if target is None else math.hypot(*target.position_m.tolist())
        if far is not None and far > self._max_target_m:
            # It went through the filter to get here: forgotten, or it drags the next poses.
            self.pose_filter.reset()
            self._drop("poses far beyond reach", f"dropped a pose whose target lies {far:.1f} m "
                       f"from the shoulder (over {self._max_target_m:g} m: centimetres, or the "
                       "rig's [operator] mapping?)")  # fmt: skip
            return self._target_while_fresh(now)
        if target is not None and target.elbow_m is not None:
            target = self._with_usable_hint(target)
        self.watchdog.feed(now)
        self._order.follow(pose)
        # A good pose: a later stale hold is about what came after it, not before.
        self._last_drop = None
        self._source_dropped_seen = self.source.stats().dropped
        self._raw_pose = pose
        self._gripper_value = pose.gripper
        self._arrived_s = pose.received_s if pose.received_s is not None else now
        self.summary.stats.add_arrival(self._arrived_s, pose.t_s)
        self._body_target = target if target is not None and target.enabled else None
        self._released = not pose.enabled
        return self._body_target

    def _with_usable_hint(self, target: HandPose) -> HandPose:
        """The target, without its elbow hint if that lies too far from the shoulder, mapped.

        A hint is checked in the body frame, after the operator mapping (in the device's frame its
        distance from the origin says nothing). A bad one costs the hint, not the pose.
        """
        try:
            checked_elbow_hint(target.elbow_m)
        except InputError as err:
            self._hints_dropped += 1
            level = logging.WARNING if self._hints_dropped == 1 else logging.DEBUG
            logger.log(level, "ignored an elbow hint (the pose is used): %s", err)
            return target.derived(elbow_m=None)
        return target

    def _hold(self, reason: str) -> None:
        """HOLD where the bus last commanded the arm; the target limiter restarts from there.

        The bus rate-limits each joint, so its last command can trail the IK's last answer by
        tens of degrees after a fast move: holding that answer kept the arm going for a quarter
        of a second after the dead-man switch was let go. The goals, and the posture the next
        solve starts from, become the last commanded joint angles instead.
        """
        self._enter(LoopState.HOLD, reason)
        stopped = {j: self._sent_rad.get(j, goal) for j, goal in self._goals.items()}
        if stopped != self._goals:  # once held, the bus sends the goals: nothing to rebuild
            self._goals = stopped
            self._posture = self._present_posture(stopped)
        assert self._posture is not None
        points = points_for_side(self._posture, self.body, self.config.side)
        self.limiter.reset(points.wrist, points.R_shoulder_hand)

    def _hold_without_input(self, now: float, aligning: bool = False) -> None:
        """HOLD for stale input or a released dead-man switch, which re-anchors the clutch.

        Released, the clutch kept its own last target, which the arm had not reached when it
        stopped (the speed limits trail it): engaging again with the hand still then drove the
        arm the rest of the way, 17 cm. It now holds the hand pose the arm stopped
        at, so the next engagement moves the arm from there. Only a stopped move to an
        ``absolute`` first pose (``aligning``) leaves the next engagement absolute: it is
        planned again. Stale input keeps the anchor: the operator never let go, and a sender
        gone wrong (centimetres, say) must not become the new zero.
        """
        stale = self.watchdog.stale(now) or not self._released
        self._hold(self._stale_reason(now) if stale else "dead-man released")
        if stale:
            return
        if aligning and self.operator_map.engage == "absolute":
            self.clutch.reset(None)
            return
        assert self._posture is not None
        hand = points_for_side(self._posture, self.body, self.config.side)
        self.clutch.reset(HandPose(now, hand.wrist, hand.R_shoulder_hand))

    def _unwrapped_goals(self, posture: ArmPosture) -> dict[str, float]:
        """The posture's rig joints, each taken in the turn nearest the current goal.

        The split into joint angles returns (−π, π]; a servo does not wrap, so 179° → −179° must
        be commanded as 179° → 181° (and then checked against the rig's range), never as a
        358° swing the other way.
        """
        joints = joints_from_posture(posture)
        return {
            j: previous + math.remainder(joints[j] - previous, 2.0 * math.pi)
            for j, previous in self._goals.items()
        }

    def _outside_range(self, goals: Mapping[str, float]) -> str | None:
        """The first joint whose goal lies outside the rig's range, or None."""
        for joint, value in goals.items():
            low, high = self.joint_ranges.get(joint, (-math.inf, math.inf))
            if not low - 1e-6 <= value <= high + 1e-6:
                return joint
        return None

    def _step(self, now: float, target: HandPose | None) -> IKResult | None:
        """Advance the state machine one cycle; sets ``self._goals`` and ``self.solved``."""
        dt = self.config.period_s
        self.solved = False
        if self.state is LoopState.IDLE or self._align_again:
            if target is None:
                if self._align_again:  # held: a release after stale input is a release too
                    self._hold_without_input(now, aligning=True)
                return None
            refused = self._refused
            if refused is not None and refused.covers(now, target.position_m, target.R_body_hand):
                return refused.answer  # the same pose, refused lately: not solved again
            start = self._posture or posture_from_joints({})
            self.solved = True
            result = self._solve(target, start, WangParameters())
            goal = self._unwrapped_goals(result.posture)
            outside = self._outside_range(goal)
            if not result.converged or outside is not None:
                self.reason = (
                    "first pose not reachable: waiting"
                    if outside is None
                    else f"first pose needs {outside} outside the rig's range: waiting"
                )
                self._refused = RefusedFirstPose(
                    now, target.position_m.copy(), target.R_body_hand.copy(), result
                )
                return result  # a move stopped before stays to plan (it followed)
            self._align_again = False
            self._alignment = AlignmentMove.plan(
                dict(self._goals), goal, self.config.align_speed_rad_s, self.config.align_min_s
            )
            self._align_started_s = now
            self._posture = result.posture
            self._stream.reset(start)  # the stream's prior reads the start the first pose had
            points = points_for_side(result.posture, self.body, self.config.side)
            self.limiter.reset(points.wrist, points.R_shoulder_hand)
            self._enter(LoopState.ALIGNING, "moving to the first pose")
            return result
        if self.state is LoopState.ALIGNING:
            assert self._alignment is not None
            if target is None:  # released or stale: the start-up move stops too
                self._hold_without_input(now, aligning=True)
                self._align_again = True  # from where it stopped, at the alignment's speed
                return None
            elapsed = now - self._align_started_s
            self._goals = self._alignment.at(elapsed)
            if self._alignment.done(elapsed):
                self._enter(LoopState.ENGAGED, "following")
            return None
        # ENGAGED or HOLD
        if target is None:
            self._hold_without_input(now)
            return None
        position, R, limited = self.limiter.step(target.position_m, target.R_body_hand, dt)
        self.summary.target_limited += int(limited)
        assert self._posture is not None
        self.solved = True
        if target.elbow_m is not None:  # a tracker saw the operator's elbow: follow its swivel
            # From the loop's own posture, as `update` takes it: a rig's reading is no typed
            # start, so it is not held to `solve(start=...)`'s check of what an arm can take.
            self._stream.posture = self._posture
            result = self._stream.solve(
                HandTarget(position, R), elbow_hint=target.elbow_m, hint_step_rad=HINT_STEP_RAD
            )
        else:
            result = self._stream.update(position, R, self._posture)
        goals = self._unwrapped_goals(result.posture)
        jump = max((abs(goals[j] - self._goals[j]) for j in goals), default=0.0)
        outside = self._outside_range(goals)
        if result.discontinuity:
            self.summary.ik_refused += 1
            self._hold("the elbow's feasible arc closed or split (following would jump)")
        elif result.converged and jump <= self.config.max_joint_jump_rad and outside is None:
            self._posture = result.posture
            self._goals = goals
            self._enter(LoopState.ENGAGED, "following")
        elif not result.converged:
            self.summary.ik_not_converged += 1
            self._hold("IK not converged")
        elif outside is not None:
            self.summary.ik_refused += 1
            self._hold(f"{outside} beyond the rig's range")
        else:
            self.summary.ik_refused += 1
            self._hold("IK would jump (at a limit)")
        return result

    # --- the run ----------------------------------------------------------------------------

    def run(self, duration_s: float | None = None) -> LoopSummary:
        """Run until the input ends, ``duration_s`` passes, a signal, or a servo fault."""
        summary = self.summary
        period = self.config.period_s
        start = self.clock()
        self.start_from(self.bus.read_present())
        next_deadline = start + period
        try:
            while True:
                t0 = self.clock()
                self._arrived_s = None
                self._gripper_value = None
                if duration_s is not None and t0 - start >= duration_s:
                    summary.stop_reason = f"ran {duration_s:g} s"
                    break
                target = self._take_input(t0)
                t_input = self.clock()
                result = self._step(t0, target)
                t1 = self.clock()
                sent = self.bus.write_goals(self._cycle_goals(), period)
                self.note_sent(sent)
                t2 = self.clock()
                present = self.bus.read_present()
                t3 = self.clock()
                clamped = tuple(j for j, r in sent.items() if r.clamps)
                for joint in clamped:
                    summary.clamps[joint] = summary.clamps.get(joint, 0) + 1
                summary.stats.add(
                    t0, input=t_input - t0, ik=t1 - t_input, write=t2 - t1, read=t3 - t2
                )
                if self.solved:
                    summary.stats.solving.append(t1 - t_input)
                if target is not None and result is not None and self._arrived_s is not None:
                    summary.stats.add_latency(t2 - self._arrived_s)
                summary.cycles += 1
                name = self.state.value
                summary.state_cycles[name] = summary.state_cycles.get(name, 0) + 1
                self._record(t0 - start, target, result, sent, present, (t0, t_input, t1, t2, t3))
                arrived = t0 if self._arrived_s is None else self._arrived_s
                self._report(summary, clamped, t2 - arrived, getattr(present, "telemetry", None))
                if self.source.exhausted and self.state is not LoopState.ALIGNING:
                    summary.stop_reason = "end of input"
                    break
                next_deadline, missed = self._deadlines.pace(
                    self.clock, self.sleep, next_deadline, period
                )
                summary.deadline_misses += missed
            self._enter(LoopState.STOPPED, summary.stop_reason)
        except ServoFault as fault:
            self._enter(LoopState.FAULT, str(fault))
            summary.fault = str(fault)
            summary.stop_reason = fault_stop_reason(fault)
        except (KeyboardInterrupt, SystemExit) as stop:
            self._enter(LoopState.STOPPED, "interrupted")
            summary.stop_reason = stop_signal_name(stop)
        finally:
            summary.duration_s = self.clock() - start
            summary.final_state = self.state
            summary.take_source_stats(self.source.stats(), summary.source_dropped)
        return summary

    def note_sent(self, sent: Mapping[str, Any]) -> None:
        """Keep the joint angles the bus sent this cycle (``JointCommandResult.sent_rad``)."""
        self._sent_rad = {j: r.sent_rad for j, r in sent.items() if j in self._goals}

    def start_from(self, present: PresentState) -> None:
        """Take the arm's measured posture as the goals to hold before the first pose."""
        arm = [j for j in self.bus.joints if j != GRIPPER]
        self._goals = {j: present.positions_rad[j] for j in arm}
        self._posture = self._present_posture({j: present.positions_rad[j] for j in arm})
        if self.operator_map.engage == "relative":  # the first engage starts at the arm's hand
            hand = points_for_side(self._posture, self.body, self.config.side)
            self.clutch.reset(HandPose(0.0, hand.wrist, hand.R_shoulder_hand))

    def _cycle_goals(self) -> dict[str, float]:
        """The arm's goals and, with a gripper, its goal: a new value counts only while ENGAGED."""
        if self.gripper is None:
            return self._goals
        value = self._gripper_value if self.state is LoopState.ENGAGED else None
        goal = self.gripper.update(value)
        return self._goals if goal is None else {**self._goals, GRIPPER: goal}

    def _report(
        self, summary: LoopSummary, clamped: tuple[str, ...], latency_s: float, telemetry: Any
    ) -> None:
        if self.on_status is None:
            return
        bus = self._bus_watch.update(self.clock(), self.bus.health())
        self.on_status(
            LoopStatus(
                self.state,
                self.reason,
                summary.stats.recent_rate_hz(),
                latency_s * 1e3,
                clamped,
                bus == "bus OK",
                summary.cycles,
                bus,
                telemetry.status_text() if telemetry is not None else "",
            )
        )

    def _record(
        self,
        t_s: float,
        target: HandPose | None,
        result: IKResult | None,
        sent: Mapping[str, Any],
        present: Any,
        times: tuple[float, float, float, float, float],
    ) -> None:
        if self.recorder is None and self.on_cycle is None:
            return
        raw = self._raw_pose
        t0, t_input, t1, t2, t3 = times
        cycle = {
            "t": round(t_s, 6),
            **({} if self.arm is None else {"arm": self.arm}),
            "state": self.state.value,
            "reason": self.reason,
            "raw_pose": message_from_pose(raw) if raw is not None else None,
            "target": None
            if target is None
            else {"position": target.position_m, "matrix": target.R_body_hand},
            "ik": None
            if result is None
            else {
                "converged": result.converged,
                "iterations": result.iterations,
                "position_error_mm": result.position_error_m * 1e3,
                "orientation_error_deg": math.degrees(result.orientation_error_rad),
                "fallback": result.fallback,
            },
            "commanded_ticks": {j: r.sent_ticks for j, r in sent.items()},
            "present_ticks": dict(present.ticks),
            "timing_ms": {
                "input": (t_input - t0) * 1e3,
                "ik": (t1 - t_input) * 1e3,
                "write": (t2 - t1) * 1e3,
                "read": (t3 - t2) * 1e3,
            },
        }
        telemetry = getattr(present, "telemetry", None)
        if telemetry is not None and telemetry.fresh:  # a few times a second, not every cycle
            cycle["telemetry"] = telemetry.record()
        if self.recorder is not None:
            self.recorder.write(cycle)
        if self.on_cycle is not None:
            self.on_cycle(cycle)
        self._raw_pose = None


__all__ = [
    "LoopState",
    "LoopStatus",
    "LoopSummary",
    "TeleopConfig",
    "TeleopLoop",
]
