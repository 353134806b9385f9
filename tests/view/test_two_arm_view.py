"""The view of a two-arm session, headless: both arms' records reach it and both arms are drawn.

A two-arm run on the shipped two_arms.toml in virtual time (the demo's sources: the figure-eight
for the right hand, its mirror image for the left), through the real dynamixel-sdk over mocked
ports. Rerun's own reader reads the view file back; the expected values are computed here from
the recording's ticks, the arm lengths and the left shoulder's place (Winter's shoulder width).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from armik_hardware.sim import ManualClock, sim_port_handler
from armik_hardware.sim.rig_chain import chain_from_rig

from armik.cli import main
from armik.config import shipped_config_path
from armik.kinematics.posture import JOINT_NAMES, forward_kinematics, posture_from_joints
from armik.teleop.arm_routing import Binding
from armik.teleop.motions import MOTIONS
from armik.teleop.recording import read_recording
from armik.teleop.session import load_setup, run_session
from armik.teleop.sources import MotionSource
from armik.teleop.two_hands import MirroredSource
from armik.view.scene import rig_scene

rerun = pytest.importorskip("rerun", reason="rerun-sdk is in the test and view extras")

MIRROR = np.diag([-1.0, 1.0, 1.0])
LEFT_SHOULDER = np.array([-0.259 * (0.30 + 0.27) / (0.186 + 0.146), 0.0, 0.0])
ARMS = ("left", "right")


def degrees(arm_rig, ticks, joint):
    spec = arm_rig.servo(joint)
    return math.degrees(
        (ticks - spec.zero_ticks) * 2 * math.pi / (4096 * spec.gear_ratio * spec.direction)
    )


@pytest.fixture(scope="module")
def two_arm_run(tmp_path_factory, read_rrd):
    from armik.view.rerun_view import RerunView

    tmp = tmp_path_factory.mktemp("two_arm_view")
    setup = load_setup(shipped_config_path("two_arms.toml"))
    view = RerunView(rig_scene(setup), live=False, save=tmp / "run.rrd")
    seen = []

    def observe(cycle):
        seen.append((cycle["t"], cycle["arm"]))
        view(cycle)

    clock = ManualClock()
    chain = chain_from_rig(setup.buses[0], clock=clock)
    motion = MOTIONS["figure8"]
    right = MotionSource(motion, clock, duration_s=4.0)
    left = MirroredSource(MotionSource(motion, clock, duration_s=4.0))
    record = tmp / "run.jsonl"
    run_session(setup, None, bindings=[Binding(right, "right"), Binding(left, "left")],
                port_handler=sim_port_handler(chain), clock=clock, sleep=clock.advance,
                record=record, on_cycle=observe)  # fmt: skip
    view.close()
    _, cycles = read_recording(record)
    return setup, list(cycles), seen, read_rrd(tmp / "run.rrd"), record


def test_on_cycle_sees_every_record_of_both_arms(two_arm_run):
    """The observer gets each arm's record each cycle, the same ones the recording holds."""
    _, cycles, seen, _, _ = two_arm_run
    assert seen == [(c["t"], c["arm"]) for c in cycles]
    per_arm = {arm: sum(1 for _, a in seen if a == arm) for arm in ARMS}
    assert per_arm["left"] == per_arm["right"] > 300
    assert {c["state"] for c in cycles if c["arm"] == "left"} >= {"ALIGNING", "ENGAGED"}


def test_each_arms_joint_series_holds_its_own_records(two_arm_run):
    """joints/<joint>/<arm>: one [commanded, present] row per record of that arm, in degrees."""
    setup, cycles, _, rrd, _ = two_arm_run
    rigs = {a.arm: a.rig for a in setup.arms}
    for arm in ARMS:
        mine = [c for c in cycles if c["arm"] == arm]
        for joint in JOINT_NAMES:
            rows = [r for r in rrd[f"/joints/{joint}/{arm}"] if r[0] is not None]
            assert len(rows) == len(mine)
            for (t, row), cycle in zip(rows[::40], mine[::40], strict=True):
                assert t == pytest.approx(cycle["t"], abs=1e-6)
                commanded, present = row["Scalars:scalars"]
                assert commanded == pytest.approx(
                    degrees(rigs[arm], cycle["commanded_ticks"][joint], joint), abs=1e-9
                )
                assert present == pytest.approx(
                    degrees(rigs[arm], cycle["present_ticks"][joint], joint), abs=1e-9
                )
    assert not any(path.startswith("/joints/") and path.count("/") == 2 for path in rrd)


def test_both_arms_are_drawn_each_at_its_shoulder(two_arm_run):
    """Right arm: FK of its angles; left arm: the mirrored FK at the left shoulder; true lengths."""
    setup, cycles, _, rrd, _ = two_arm_run
    body = setup.body.body
    rigs = {a.arm: a.rig for a in setup.arms}
    by_time = {(c["arm"], round(c["t"], 6)): c for c in cycles}
    for arm, shoulder, mirror in (("right", np.zeros(3), np.eye(3)),
                                  ("left", LEFT_SHOULDER, MIRROR)):  # fmt: skip
        drawn = rrd[f"/world/{arm}/arm/segments"]
        assert len(drawn) > 50
        for t, row in drawn[::10]:
            cycle = by_time[(arm, round(t, 6))]
            joints = {
                j: math.radians(degrees(rigs[arm], v, j))
                for j, v in cycle["commanded_ticks"].items()
                if j in JOINT_NAMES
            }
            fk = forward_kinematics(posture_from_joints(joints), body)
            chain = np.array([fk.shoulder, fk.elbow, fk.wrist, fk.grip]) @ mirror.T + shoulder
            strips = np.asarray(row["LineStrips3D:strips"])
            np.testing.assert_allclose(strips[:, 0], chain[:3], atol=1e-6)  # float32 in the file
            np.testing.assert_allclose(strips[:, 1], chain[1:], atol=1e-6)
            lengths = np.linalg.norm(strips[:, 1] - strips[:, 0], axis=1)
            np.testing.assert_allclose(
                lengths, [body.upper_arm_m, body.forearm_m, body.hand_m], atol=1e-6
            )
        targets = rrd[f"/world/{arm}/target"]
        for t, row in targets[::10]:
            cycle = by_time[(arm, round(t, 6))]
            np.testing.assert_allclose(row["Transform3D:translation"][0],
                                       np.asarray(cycle["target"]["position"]) + shoulder,
                                       atol=1e-6)  # fmt: skip
    trunk = np.asarray(rrd["/world/trunk"][0][1]["LineStrips3D:strips"][0])
    np.testing.assert_allclose(sorted(trunk[:, 0]), [LEFT_SHOULDER[0], 0.0], atol=1e-6)


def test_armik_view_of_a_two_arm_recording_draws_both_arms(two_arm_run, tmp_path, capsys, read_rrd):
    """`armik view REC --save FILE` on a two-arm recording: both arms, every record on the timeline."""
    _, cycles, _, _, record = two_arm_run
    out = tmp_path / "again.rrd"
    assert main(["view", str(record), "--save", str(out)]) == 0
    assert f"{len(cycles)} records (one per arm per cycle, both arms)" in capsys.readouterr().out
    rrd = read_rrd(out)
    for arm in ARMS:
        times = [c["t"] for c in cycles if c["arm"] == arm]
        rows = [r for r in rrd[f"/joints/wrist_flexion/{arm}"] if r[0] is not None]
        assert [t for t, _ in rows] == pytest.approx(times, abs=1e-6)
        assert len(rrd[f"/world/{arm}/arm/segments"]) > 50
        assert len(rrd[f"/world/{arm}/present"]) > 50
        states = [row["StateChange:state"][0] for _, row in rrd[f"/loop/state/{arm}"]]
        assert states[0] == "ALIGNING" and states[-2:] == ["ENGAGED", "STOPPED"]  # its end line
    assert "/world/arm/segments" not in rrd  # the one-arm entity is not drawn for two arms


def test_a_two_arm_recording_with_a_one_arm_rig_is_refused_in_one_line(
    two_arm_run, tmp_path, capsys
):
    """Both arms' records drawn as one arm would be wrong: exit 2, one line naming --rig."""
    _, _, _, _, record = two_arm_run
    one_arm = shipped_config_path("rig.toml")
    code = main(["view", str(record), "--rig", str(one_arm), "--save", str(tmp_path / "x.rrd")])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "two-arm recording" in err and "--rig" in err
    assert not (tmp_path / "x.rrd").exists()
