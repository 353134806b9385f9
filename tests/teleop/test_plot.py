"""The demo's figure: built from a recording, the motion fills its time axis."""

from __future__ import annotations

import math

import numpy as np
import pytest
from armik_hardware.mapping import ticks_from_rad

from armik.teleop.plot import KEPT_ALIGNMENT_S, _motion_start, plot_run, trace_from_recording
from armik.teleop.recording import RecordingWriter
from armik.teleop.session import load_setup


@pytest.fixture
def recording(tmp_path):
    """Two seconds aligning, then following: elbow ticks for known angles, a known target."""
    setup = load_setup()
    path = tmp_path / "run.jsonl"
    with RecordingWriter(path, rig_name="default", rig_path=None, config={}) as writer:
        for k in range(300):
            t = k * 0.01
            state = "ALIGNING" if t < 2.0 else "ENGAGED"
            elbow = math.radians(20.0 + 10.0 * t)
            ticks = {
                s.joint: ticks_from_rad(elbow if s.joint == "elbow_flexion" else 0.0,
                                        s.zero_ticks, s.direction, s.gear_ratio)
                for s in setup.rig.servos
            }  # fmt: skip
            writer.write(
                {"t": t, "state": state, "reason": "", "commanded_ticks": ticks,
                 "present_ticks": ticks, "target": {"position": [0.1, 0.3, -0.2 + t / 100],
                                                    "matrix": np.eye(3)}}
            )  # fmt: skip
    return setup, path


def test_the_trace_holds_angles_targets_and_the_rigs_ranges(recording):
    """Ticks come back as the angles written; targets and ranges are carried for the figure."""
    setup, path = recording
    trace = trace_from_recording(path, setup.rig)
    np.testing.assert_allclose(
        np.degrees(trace.commanded_rad["elbow_flexion"][[0, 250]]), [20.0, 45.0], atol=0.1
    )
    np.testing.assert_allclose(trace.target_m[100], [0.1, 0.3, -0.19])
    assert trace.ranges_rad["wrist_abduction"] == (-0.5533, 0.3578)
    assert trace.t_s[_motion_start(trace)] == pytest.approx(2.0)


def test_the_figure_is_written_and_its_time_axis_starts_just_before_the_motion(
    recording, tmp_path, monkeypatch
):
    """The alignment is cut to its last KEPT_ALIGNMENT_S: the joint panels start there."""
    import matplotlib.figure

    setup, path = recording
    seen = []
    original = matplotlib.figure.Figure.savefig

    def spy(self, *args, **kwargs):
        seen.extend(
            ax.get_xlim()[0] for ax in self.axes if ax.get_title(loc="left").endswith("(°)")
        )
        return original(self, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", spy)
    out = plot_run(trace_from_recording(path, setup.rig), setup.body.body, tmp_path / "p.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(seen) == 7
    assert all(2.0 - KEPT_ALIGNMENT_S - 0.2 <= x0 <= 2.0 - KEPT_ALIGNMENT_S + 0.05 for x0 in seen)
