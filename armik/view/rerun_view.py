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
    loop/log             TextLog       each transition with its reason
    loop/ik_error_mm     Scalars

Time is the timeline ``time`` (seconds since the start of the run). Rerun's Python archetypes
cost 0.1–0.4 ms each to build, more than a 100 Hz loop can spare for ~25 of them a cycle, so
the joint series are buffered and sent as columns, the 3-D scene and the margins are drawn at
``scene_rate_hz`` (the newest cycle), and in a live run (``threaded``) all of it happens on a
worker thread: the loop's ``on_cycle`` only appends the record to a queue.
"""

from __future__ import annotations

import logging
import math
import os
import sys
import threading
from collections import deque
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from armik.errors import UsageError
from armik.kinematics.limits import LIMIT_NAMES
from armik.kinematics.posture import JOINT_NAMES, ArmPoints
from armik.view.scene import CycleScene, SceneBuilder, margin_colour

logger = logging.getLogger(__name__)

APPLICATION_ID = "armik"
TIMELINE = "time"
#: Port of the spawned viewer (Rerun's default: a viewer already running there is reused).
VIEWER_PORT = 9876
_PRESENT_GREY = (150, 150, 150)
_TARGET_AXIS_M = 0.08
_ACHIEVED_AXIS_M = 0.05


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


def check_view(*, live: bool, save: str | Path | None) -> None:
    """Refuse a view that cannot open, before anything starts (without importing Rerun).

    Raises:
        UsageError: Rerun is missing, neither ``live`` nor ``save``, or ``live`` with no display.
    """
    import importlib.util

    if importlib.util.find_spec("rerun") is None:
        raise UsageError(
            "the view needs Rerun (rerun-sdk), not installed: pip install 'armik[view]'"
        )
    if not live and save is None:
        raise UsageError("the view needs a viewer (--view) or a file (--save FILE.rrd)")
    if live and not has_display():
        raise UsageError(
            "--view: no display here for the Rerun viewer; use --save FILE.rrd and open it "
            "with `rerun FILE.rrd` where there is one"
        )


def has_display() -> bool:
    """True when a native viewer window can open (always off Linux; DISPLAY/WAYLAND on Linux)."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _viewer_executable() -> str | None:
    """The ``rerun`` viewer beside this Python (a venv not on PATH), or None: search PATH."""
    beside = Path(sys.executable).parent / ("rerun.exe" if sys.platform == "win32" else "rerun")
    return str(beside) if beside.is_file() else None


def blueprint(rr: Any) -> Any:
    """The layout: the 3-D arm left; joints, limit margins, loop state and log right."""
    rrb = rr.blueprint
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(
                origin="world",
                name="arm",
                # In front of the person and to the side of the arm, looking at the hand's space.
                eye_controls=rrb.EyeControls3D(
                    position=(0.75, 0.95, 0.15), look_target=(0.0, 0.15, -0.2), eye_up=(0, 0, 1)
                ),
            ),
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
        builder: Turns records into scenes (rig, body, limits, side).
        live: Spawn the native viewer and stream to it.
        save: Also (or only) write the view to this ``.rrd`` file.
        name: Recording name shown in the viewer.
        threaded: Log on a worker thread (a live loop); otherwise in the caller (a recording).
        scene_rate_hz: How often the 3-D scene and the margins are drawn, at most.

    Raises:
        UsageError: Rerun is missing, neither ``live`` nor ``save`` was asked for, or ``live``
            without a display.
    """

    #: Joint rows buffered before they are sent as columns.
    BATCH_ROWS = 50

    def __init__(
        self,
        builder: SceneBuilder,
        *,
        live: bool,
        save: str | Path | None,
        name: str = "armik",
        threaded: bool = False,
        scene_rate_hz: float = 25.0,
    ) -> None:
        check_view(live=live, save=save)
        rr = import_rerun()
        self.rr, self.builder = rr, builder
        self.cycles = 0
        self.scenes = 0
        self._scene_period_s = 1.0 / scene_rate_hz
        self._last_scene_s = -math.inf
        self._failed = False
        self._state: str | None = None
        self._times: list[float] = []
        self._rows: list[list[float]] = []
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
        self.stream.set_sinks(*sinks, default_blueprint=blueprint(rr))
        self._log_static()
        self._queue: deque[Mapping[str, Any]] = deque(maxlen=10_000)
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._worker: threading.Thread | None = None
        if threaded:
            self._worker = threading.Thread(target=self._work, name="armik-view", daemon=True)
            self._worker.start()

    def _log_static(self) -> None:
        rr, stream = self.rr, self.stream
        stream.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        outline = self.builder.shoulder_cone_outline()
        stream.log(
            "world/shoulder_cone",
            rr.LineStrips3D([outline], colors=[(90, 140, 220)], radii=0.002),
            static=True,
        )
        x = -0.36 if self.builder.side == "right" else 0.36  # the other shoulder
        trunk = [[[0.0, 0.0, 0.0], [x, 0.0, 0.0]], [[x / 2, 0.0, 0.0], [x / 2, 0.0, -0.5]]]
        stream.log(
            "world/trunk", rr.LineStrips3D(trunk, colors=[(60, 60, 60)], radii=0.01), static=True
        )
        for joint in JOINT_NAMES:
            stream.log(
                f"joints/{joint}",
                rr.SeriesLines(
                    names=["commanded", "present"],
                    colors=[(60, 110, 230), (240, 140, 20)],
                    widths=[2.5, 1.5],
                ),
                static=True,
            )
        stream.log("limits", rr.SeriesLines(names=list(LIMIT_NAMES)), static=True)

    # --- feeding ------------------------------------------------------------------------------

    def log_cycle(self, cycle: Mapping[str, Any]) -> None:
        """Take one cycle record; a view error is logged once and the view stops, never the run."""
        if self._failed:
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
            self._failed = True
            logger.warning("the view stopped after %d cycles: %s", self.cycles, err)

    def _work(self) -> None:
        while not self._stop.is_set():
            self._wake.wait(self._scene_period_s)
            self._wake.clear()
            self._drain()

    def _drain(self) -> None:
        while self._queue and not self._failed:
            self._guarded(self._ingest, self._queue.popleft())
        if not self._failed:
            self._guarded(self._flush)

    def _ingest(self, cycle: Mapping[str, Any]) -> None:
        rr, stream = self.rr, self.stream
        t_s = float(cycle.get("t", 0.0))
        builder = self.builder
        commanded = builder.joints_from_ticks(cycle.get("commanded_ticks"))
        present = builder.joints_from_ticks(cycle.get("present_ticks"))
        row = []
        for joint in JOINT_NAMES:
            row += [math.degrees(commanded.get(joint, math.nan))]
            row += [math.degrees(present.get(joint, math.nan))]
        self._times.append(t_s)
        self._rows.append(row)
        self.cycles += 1
        state = str(cycle.get("state", ""))
        if state != self._state:
            stream.set_time(TIMELINE, duration=t_s)
            stream.log("loop/state", rr.StateChange(state=state))
            stream.log("loop/log", rr.TextLog(f"{state}: {cycle.get('reason', '')}", level="INFO"))
            self._state = state
        if t_s - self._last_scene_s >= self._scene_period_s:
            self._last_scene_s = t_s
            stream.set_time(TIMELINE, duration=t_s)
            self._log_scene(builder.scene(cycle))
        if len(self._rows) >= self.BATCH_ROWS:
            self._flush()

    def _flush(self) -> None:
        """Send the buffered joint rows as columns (one call per joint)."""
        if not self._rows:
            return
        rr = self.rr
        times = rr.TimeColumn(TIMELINE, duration=np.asarray(self._times))
        rows = np.asarray(self._rows)
        for k, joint in enumerate(JOINT_NAMES):
            self.stream.send_columns(
                f"joints/{joint}",
                indexes=[times],
                columns=rr.Scalars.columns(scalars=rows[:, 2 * k : 2 * k + 2]),
            )
        self._times, self._rows = [], []

    # --- drawing ------------------------------------------------------------------------------

    def _log_scene(self, scene: CycleScene) -> None:
        rr, stream = self.rr, self.stream
        self.scenes += 1
        if scene.position_error_mm is not None:
            stream.log("loop/ik_error_mm", rr.Scalars(scene.position_error_mm))
        stream.log("limits", rr.Scalars([scene.margins_deg[name] for name in LIMIT_NAMES]))
        if scene.commanded is not None:
            self._log_arm(scene.commanded, scene.margins_deg)
        if scene.present is not None:
            p = scene.present
            chain = [p.shoulder, p.elbow, p.wrist, p.grip]
            stream.log(
                "world/present", rr.LineStrips3D([chain], colors=[_PRESENT_GREY], radii=0.004)
            )
            self._log_frame("world/achieved", p.wrist, p.R_shoulder_hand, _ACHIEVED_AXIS_M)
        if scene.target_position_m is not None and scene.R_body_target is not None:
            self._log_frame(
                "world/target", scene.target_position_m, scene.R_body_target, _TARGET_AXIS_M
            )
        if scene.swivel_circle_m is not None:
            stream.log(
                "world/swivel_circle",
                rr.LineStrips3D([scene.swivel_circle_m], colors=[(240, 170, 40)], radii=0.002),
            )

    def _log_arm(self, points: ArmPoints, margins: Mapping[str, float]) -> None:
        rr = self.rr
        shoulder = min(margins["shoulder_cone"], margins["shoulder_axial_rotation"])
        elbow = min(margins["elbow_flexion"], margins["forearm_pronation"])
        wrist = margins["wrist_ellipse"]
        strips = [
            [points.shoulder, points.elbow],
            [points.elbow, points.wrist],
            [points.wrist, points.grip],
        ]
        colours = [margin_colour(shoulder), margin_colour(elbow), margin_colour(wrist)]
        self.stream.log("world/arm/segments", rr.LineStrips3D(strips, colors=colours, radii=0.015))
        self.stream.log(
            "world/arm/joints",
            rr.Points3D(
                [points.shoulder, points.elbow, points.wrist],
                colors=[margin_colour(margins["shoulder_cone"]), colours[1], colours[2]],
                radii=0.025,
            ),
        )

    def _log_frame(self, path: str, origin: Any, R: Any, axis_m: float) -> None:
        rr = self.rr
        self.stream.log(
            path, rr.Transform3D(translation=origin, mat3x3=R), rr.TransformAxes3D(axis_m)
        )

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
