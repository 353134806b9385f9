"""Logging scenes to Rerun: the live viewer, a ``.rrd`` view file, or both.

Entity layout (the same live and from a recording, so a saved file reads like the live view)::

    world/arm/segments   LineStrips3D  upper arm, forearm, hand; each coloured by its limit margin
    world/arm/joints     Points3D      S, E, W; shoulder by the cone, elbow, wrist by the ellipse
    world/present        LineStrips3D  the arm the servos report (thin, grey)
    world/target         Transform3D + TransformAxes3D   the target hand pose
    world/achieved       Transform3D + TransformAxes3D   the hand pose the servos reached
    world/swivel_circle  LineStrips3D  the elbow's circle for the target wrist
    world/shoulder_cone  LineStrips3D  (static) where the cone's edge puts the elbow
    joints/<joint>       Scalars       [commanded, present], degrees, every cycle
    limits               Scalars       one margin per limit (LIMIT_NAMES), degrees, > 0 inside
    loop/state           StateChange   IDLE, ALIGNING, ENGAGED, HOLD, …
    loop/log             TextLog       each transition with its reason; how the session ended
    loop/ik_error_mm     Scalars
    world/trunk          LineStrips3D  (static) the line between the shoulders and a spine

A two-arm rig has this set once per arm (`armik.view.arm_log`): ``world/left/arm/segments``,
``world/right/target``, …, and series as children, ``joints/<joint>/left``, ``limits/right``,
``loop/state/left``; both arms are drawn in the scene frame (the right arm's body frame, the
left shoulder along −X: `armik.kinematics.arm_placement`).

Time is the timeline ``time`` (seconds since the start of the run). Rerun's Python archetypes
cost 0.1–0.4 ms each to build, more than a 100 Hz loop can spare for ~25 of them a cycle, so
the joint series are buffered and sent as columns, the 3-D scene and the margins are drawn at
``scene_rate_hz`` (the newest cycle), and in a live run (``threaded``) all of it happens on a
worker thread: the loop's ``on_cycle`` only appends the record to a queue.
"""

from __future__ import annotations

import logging
import os
import sys
import threading
from collections import deque
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from armik.errors import UsageError
from armik.kinematics.posture import JOINT_NAMES
from armik.teleop.recording import record_time
from armik.view.arm_log import TIMELINE, ArmLog
from armik.view.scene import RigScene, SceneBuilder

logger = logging.getLogger(__name__)

APPLICATION_ID = "armik"
__all__ = ["TIMELINE", "RerunView", "blueprint", "check_view", "has_display", "import_rerun"]
#: Port of the spawned viewer (Rerun's default: a viewer already running there is reused).
VIEWER_PORT = 9876


def import_rerun() -> Any:
    """The ``rerun`` module.

    Raises:
        UsageError: Rerun is not installed (one line saying how to get it).
    """
    try:
        import rerun
    except ImportError as err:
        raise UsageError(
            "the view needs Rerun (rerun-sdk), not installed: pip install 'armik[view]'"
        ) from err
    return rerun


def check_view(*, live: bool, save: str | Path | None) -> bool:
    """Refuse a view that cannot open, before anything starts (without importing Rerun).

    Returns:
        Whether the viewer window opens: ``live``, unless there is no display and the view has
        a file to go to (``save``), which it then goes to alone (said in one warning).

    Raises:
        UsageError: Rerun is missing, neither ``live`` nor ``save``, or ``live`` with no display
            and no file.
    """
    import importlib.util

    if importlib.util.find_spec("rerun") is None:
        raise UsageError(
            "the view needs Rerun (rerun-sdk), not installed: pip install 'armik[view]'"
        )
    if not live and save is None:
        raise UsageError("the view needs a viewer (--view) or a file (--save FILE.rrd)")
    if live and not has_display():
        if save is None:
            raise UsageError(
                "no display here for the Rerun viewer window; use --save FILE.rrd and open it "
                "with `rerun FILE.rrd` where there is one"
            )
        logger.warning(
            "no display here for the Rerun viewer window: the view goes to %s only (open it "
            "with `rerun %s` where there is one)",
            save,
            save,
        )
        return False
    return live


def ended_text(end: Mapping[str, Any]) -> str:
    """A recording's end line in words: ``"STOPPED (end of input)"``, ``"FAULT: servo ID 4 …"``."""
    state = end.get("final_state") or "before its loop ran"
    text = str(state)
    if end.get("fault"):
        text += f": {end['fault']}"
    elif end.get("stop_reason"):
        text += f" ({end['stop_reason']})"
    if end.get("error"):
        text += f"; then {end['error']}" if end.get("final_state") else f": {end['error']}"
    return text


def has_display() -> bool:
    """True when a native viewer window can open (always off Linux; DISPLAY/WAYLAND on Linux)."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _viewer_executable() -> str | None:
    """The ``rerun`` viewer beside this Python (a venv not on PATH), or None: search PATH."""
    beside = Path(sys.executable).parent / ("rerun.exe" if sys.platform == "win32" else "rerun")
    return str(beside) if beside.is_file() else None


def blueprint(rr: Any, scene: RigScene | None = None) -> Any:
    """The layout: the 3-D arm(s) left; joints, limit margins, loop state and log right.

    One arm is seen from in front of the person and to the side of the arm; two arms from in
    front of the middle of the shoulders, farther back.
    """
    rrb = rr.blueprint
    if scene is not None and scene.two_arms:
        middle = (scene.shoulders_m["left"][0] + scene.shoulders_m["right"][0]) / 2.0
        eye = rrb.EyeControls3D(
            position=(middle + 0.55, 1.35, 0.3), look_target=(middle, 0.15, -0.2), eye_up=(0, 0, 1)
        )
    else:
        # In front of the person and to the side of the arm, looking at the hand's space.
        eye = rrb.EyeControls3D(
            position=(0.75, 0.95, 0.15), look_target=(0.0, 0.15, -0.2), eye_up=(0, 0, 1)
        )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="world", name="arm", eye_controls=eye),
            rrb.Vertical(
                rrb.Grid(
                    *(
                        rrb.TimeSeriesView(origin=f"joints/{joint}", name=f"{joint} (°)")
                        for joint in JOINT_NAMES
                    ),
                    grid_columns=2,
                ),
                rrb.TimeSeriesView(origin="limits", name="limit margins (°, > 0 inside)"),
                rrb.StateTimelineView(origin="loop/state", name="loop state"),
                rrb.TextLogView(origin="loop/log", name="transitions"),
                row_shares=[4, 2, 1, 1],
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


class RerunView:
    """A Rerun recording stream fed with cycle records (``on_cycle`` of the loop).

    Args:
        scene: Turns records into scenes: a `RigScene` (one builder per arm) or one arm's
            `SceneBuilder`.
        live: Spawn the native viewer and stream to it.
        save: Also (or only) write the view to this ``.rrd`` file.
        name: Recording name shown in the viewer.
        threaded: Log on a worker thread (a live loop); otherwise in the caller (a recording).
        scene_rate_hz: How often each arm's 3-D scene and margins are drawn, at most.

    Raises:
        UsageError: Rerun is missing, neither ``live`` nor ``save`` was asked for, or ``live``
            without a display.
    """

    def __init__(
        self,
        scene: RigScene | SceneBuilder,
        *,
        live: bool,
        save: str | Path | None,
        name: str = "armik",
        threaded: bool = False,
        scene_rate_hz: float = 25.0,
    ) -> None:
        live = check_view(live=live, save=save)
        rr = import_rerun()
        self.rr = rr
        self.scene = RigScene.of(scene)
        #: Records drawn (a two-arm rig has one per arm per cycle); records of no known arm;
        #: records without a usable time ``t`` (not drawn: a hand-edited recording).
        self.cycles = 0
        self.skipped = 0
        self.malformed = 0
        #: Why the view stopped (it never stops a run), or None.
        self.failure: str | None = None
        self._scene_period_s = 1.0 / scene_rate_hz
        self.stream = rr.RecordingStream(APPLICATION_ID)
        self.stream.send_recording_name(name)
        sinks = []
        if live:
            # The viewer's server listens on every interface by default: keep it on loopback.
            viewer = rr.Viewer.spawn(
                port=VIEWER_PORT,
                executable_path=_viewer_executable(),
                extra_args=["--bind", "127.0.0.1"],
            )
            sinks.append(rr.GrpcSink(viewer.url))
        if save is not None:
            sinks.append(rr.FileSink(str(save)))
        self.stream.set_sinks(*sinks, default_blueprint=blueprint(rr, self.scene))
        self.arms = {
            arm: ArmLog(rr, self.stream, builder, self._scene_period_s)
            for arm, builder in self.scene.builders.items()
        }
        self._log_static()
        self._queue: deque[Mapping[str, Any]] = deque(maxlen=10_000)
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._worker: threading.Thread | None = None
        if threaded:
            self._worker = threading.Thread(target=self._work, name="armik-view", daemon=True)
            self._worker.start()

    @property
    def scenes(self) -> int:
        """3-D scenes drawn, all arms together."""
        return sum(arm.scenes for arm in self.arms.values())

    def _log_static(self) -> None:
        rr, stream = self.rr, self.stream
        stream.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        stream.log(
            "world/trunk",
            rr.LineStrips3D(self.scene.trunk_m(), colors=[(60, 60, 60)], radii=0.01),
            static=True,
        )
        for arm in self.arms.values():
            arm.log_static()

    # --- feeding ------------------------------------------------------------------------------

    def log_cycle(self, cycle: Mapping[str, Any]) -> None:
        """Take one cycle record; a view error is logged once and the view stops, never the run."""
        if self.failure is not None:
            return
        if self._worker is not None:
            self._queue.append(cycle)
            self._wake.set()
            return
        self._guarded(self._ingest, cycle)

    __call__ = log_cycle

    def _guarded(self, work: Any, *args: Any) -> None:
        try:
            work(*args)
        except Exception as err:  # noqa: BLE001 - a view must never stop the arm's loop
            self.failure = f"{type(err).__name__}: {err}"
            logger.warning("the view stopped after %d cycles: %s", self.cycles, err)

    def _work(self) -> None:
        while not self._stop.is_set():
            self._wake.wait(self._scene_period_s)
            self._wake.clear()
            self._drain()

    def _drain(self) -> None:
        while self._queue and self.failure is None:
            self._guarded(self._ingest, self._queue.popleft())
        if self.failure is None:
            self._guarded(self._flush)

    def log_end(self, end: Mapping[str, Any], t_s: float) -> None:
        """Log how the session ended (a recording's end line) at ``t_s`` on the timeline."""
        if self.failure is not None:
            return
        self._guarded(self._log_end, end, t_s)

    def _log_end(self, end: Mapping[str, Any], t_s: float) -> None:
        rr, stream = self.rr, self.stream
        self._flush()
        stream.set_time(TIMELINE, duration=t_s)
        text = ended_text(end)
        bad = end.get("final_state") == "FAULT" or end.get("error") is not None
        level = "ERROR" if bad else "INFO"
        stream.log("loop/log", rr.TextLog(f"session ended {text}", level=level))
        for arm, log in self.arms.items():
            state = (end.get("arms") or {}).get(arm, end) if arm is not None else end
            if state.get("final_state"):
                stream.log(log.series("loop/state"), rr.StateChange(state=state["final_state"]))

    def _ingest(self, cycle: Mapping[str, Any]) -> None:
        builder = self.scene.builder_for(cycle)
        if builder is None:  # a record of an arm this rig lacks: not drawn, counted
            self.skipped += 1
            return
        t = record_time(cycle)
        if t is None:
            self.malformed += 1  # nowhere on the timeline to put it
            return
        self.cycles += 1
        self.arms[builder.arm].ingest(cycle, t)

    def _flush(self) -> None:
        for arm in self.arms.values():
            arm.flush()

    def close(self) -> None:
        """Log what is queued, flush and close every sink (the ``.rrd`` file gets its footer)."""
        if self._worker is not None:
            self._stop.set()
            self._wake.set()
            self._worker.join()
            self._worker = None
        self._drain()
        self.stream.flush()
        self.stream.disconnect()
