"""The view, headless: a run writes a Rerun file, and Rerun's own reader finds the run in it.

Runs use the simulated rig in virtual time (the loop's real code, the real dynamixel-sdk over the
mocked port); the expected joint angles are computed here from the recording's ticks with the
rig's tick formula, and the drawn geometry is checked against the arm's lengths.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from armik_hardware.sim import ManualClock, sim_port_handler
from armik_hardware.sim.rig_chain import chain_from_rig

from armik.cli import main
from armik.kinematics.posture import JOINT_NAMES
from armik.teleop.motions import MOTIONS
from armik.teleop.recording import read_recording
from armik.teleop.session import load_setup, run_session
from armik.teleop.sources import MotionSource
from armik.view.scene import SceneBuilder, margin_colour

rerun = pytest.importorskip("rerun", reason="rerun-sdk is in the test and view extras")


def virtual_run(tmp_path, on_cycle, seconds=4.0):
    setup = load_setup()
    clock = ManualClock()
    chain = chain_from_rig(setup.rig, clock=clock)
    source = MotionSource(MOTIONS["figure8"], clock, duration_s=seconds)
    record = tmp_path / "run.jsonl"
    run_session(setup, source, port_handler=sim_port_handler(chain), clock=clock,
                sleep=clock.advance, record=record, on_cycle=on_cycle)  # fmt: skip
    _, cycles = read_recording(record)
    return setup, list(cycles)


def expected_degrees(setup, ticks, joint):
    spec = setup.rig.servo(joint)
    return math.degrees(
        (ticks - spec.zero_ticks) * 2 * math.pi / (4096 * spec.gear_ratio * spec.direction)
    )


@pytest.fixture(scope="module")
def viewed_run(tmp_path_factory, read_rrd):
    from armik.view.rerun_view import RerunView

    tmp = tmp_path_factory.mktemp("view")
    setup = load_setup()
    builder = SceneBuilder(setup.rig, setup.body.body, setup.body.limits, setup.teleop.side)
    view = RerunView(builder, live=False, save=tmp / "run.rrd")
    setup, cycles = virtual_run(tmp, view, seconds=3.0)
    view.close()
    return setup, cycles, read_rrd(tmp / "run.rrd"), tmp / "run.jsonl"


def test_every_cycle_is_a_joint_row_commanded_and_present(viewed_run):
    """Each joint's series holds one [commanded, present] row per cycle, in degrees, at its time."""
    setup, cycles, rrd, _ = viewed_run
    assert len(cycles) > 250
    for joint in JOINT_NAMES:
        rows = [r for r in rrd[f"/joints/{joint}"] if r[0] is not None]
        assert len(rows) == len(cycles)
        for (t, row), cycle in zip(rows, cycles, strict=True):
            assert t == pytest.approx(cycle["t"], abs=1e-6)
            commanded, present = row["Scalars:scalars"]
            assert commanded == pytest.approx(
                expected_degrees(setup, cycle["commanded_ticks"][joint], joint), abs=1e-9
            )
            assert present == pytest.approx(
                expected_degrees(setup, cycle["present_ticks"][joint], joint), abs=1e-9
            )


def test_the_loop_states_are_on_the_timeline_in_order(viewed_run):
    """The state lane holds each transition once, in the order the loop went through them."""
    _, cycles, rrd, _ = viewed_run
    logged = [row["StateChange:state"][0] for _, row in rrd["/loop/state"]]
    transitions = [
        c["state"] for i, c in enumerate(cycles) if i == 0 or c["state"] != cycles[i - 1]["state"]
    ]
    # Then the session's end, as `armik view` of the recording draws it: a live view's timeline
    # ended at the last cycle's ENGAGED, never saying it stopped (a review).
    assert logged == [*transitions, "STOPPED"] and transitions[-1] == "ENGAGED"
    texts = [row["TextLog:text"][0] for _, row in rrd["/loop/log"]]
    assert texts[-2] == "ENGAGED: following"
    assert texts[-1] == "session ended STOPPED (end of input)"


def test_the_drawn_arm_has_the_bodys_lengths_and_the_swivel_circle_its_geometry(viewed_run):
    """Segments are 0.30 / 0.27 / 0.08 m; every swivel-circle point is an elbow for the target wrist."""
    setup, _, rrd, _ = viewed_run
    body = setup.body.body
    segments = rrd["/world/arm/segments"]
    circles = dict(rrd["/world/swivel_circle"])
    targets = dict(rrd["/world/target"])
    assert len(segments) > 50 and len(targets) > 50
    for _, row in segments:
        lengths = [
            np.linalg.norm(np.subtract(*strip[::-1])) for strip in row["LineStrips3D:strips"]
        ]
        np.testing.assert_allclose(
            lengths, [body.upper_arm_m, body.forearm_m, body.hand_m], atol=1e-6
        )
    checked = 0
    for t, row in targets.items():
        if t not in circles:
            continue
        wrist = np.asarray(row["Transform3D:translation"])
        ring = np.asarray(circles[t]["LineStrips3D:strips"][0])
        np.testing.assert_allclose(np.linalg.norm(ring, axis=1), body.upper_arm_m, atol=1e-5)
        np.testing.assert_allclose(np.linalg.norm(ring - wrist, axis=1), body.forearm_m, atol=1e-5)
        checked += 1
    assert checked > 50


def test_a_one_arm_rig_keeps_its_entities_and_its_own_frame(viewed_run):
    """No per-arm entities for one arm; its shoulder at the origin, the other one in the trunk."""
    _, _, rrd, _ = viewed_run
    assert not [path for path in rrd if "/left" in path or "/right" in path]
    expected = {"/world/arm/segments", "/world/arm/joints", "/world/present", "/world/target",
                "/world/achieved", "/world/swivel_circle", "/world/shoulder_cone", "/world/trunk",
                "/limits", "/loop/state", "/loop/log", "/loop/ik_error_mm",
                *(f"/joints/{joint}" for joint in JOINT_NAMES)}  # fmt: skip
    assert expected <= set(rrd)
    for _, row in rrd["/world/arm/segments"]:
        np.testing.assert_allclose(row["LineStrips3D:strips"][0][0], [0.0, 0.0, 0.0], atol=1e-7)
    other = -0.259 * (0.30 + 0.27) / (0.186 + 0.146)  # Winter's shoulder width, 0.259 H
    trunk = np.asarray(rrd["/world/trunk"][0][1]["LineStrips3D:strips"][0])
    np.testing.assert_allclose(sorted(trunk[:, 0]), [other, 0.0], atol=1e-6)


def test_limit_margins_are_logged_and_coloured_inside(viewed_run):
    """Five margins per drawn scene; the IK stays inside, so no segment is drawn as outside."""
    _, _, rrd, _ = viewed_run
    margins = np.array([row["Scalars:scalars"] for t, row in rrd["/limits"] if t is not None])
    assert margins.shape[1] == 5 and np.all(np.isfinite(margins))
    assert margins.min() > -0.5  # degrees: the commanded postures respect the human limits
    outside = margin_colour(-1.0)
    for _, row in rrd["/world/arm/segments"]:
        colours = {tuple((c >> s) & 0xFF for s in (24, 16, 8)) for c in row["LineStrips3D:colors"]}
        assert outside not in colours


def test_margin_colours_run_green_to_red_to_magenta():
    """Far inside is green, at the edge red, outside magenta."""
    green, edge, outside = margin_colour(30.0), margin_colour(0.0), margin_colour(-2.0)
    assert green[1] > green[0] and edge[0] > edge[1] and outside == (200, 0, 200)


def test_a_live_run_through_the_view_process_writes_the_file(tmp_path, read_rrd):
    """The view as `--view`/`--save` run it: in a child process fed by the loop's on_cycle."""
    from armik.view.process import ViewProcess

    setup = load_setup()
    builder = SceneBuilder(setup.rig, setup.body.body, setup.body.limits, setup.teleop.side)
    view = ViewProcess(builder, live=False, save=tmp_path / "live.rrd", name="test")
    _, cycles = virtual_run(tmp_path, view, seconds=1.5)
    view.close()
    assert view.cycles == len(cycles) and view.dropped == 0
    rows = [r for r in read_rrd(tmp_path / "live.rrd")["/joints/elbow_flexion"] if r[0] is not None]
    assert len(rows) == len(cycles)


def test_armik_view_turns_a_recording_into_a_view_file(viewed_run, tmp_path, capsys, read_rrd):
    """`armik view REC --save FILE` holds the recording's cycles on the timeline."""
    _, cycles, _, record = viewed_run
    out = tmp_path / "again.rrd"
    assert main(["view", str(record), "--save", str(out)]) == 0
    said = capsys.readouterr().out
    assert f"{len(cycles)} cycles" in said
    assert "the session ended STOPPED (end of input)" in said  # the recording's end line
    rrd = read_rrd(out)
    rows = [r for r in rrd["/joints/wrist_flexion"] if r[0] is not None]
    assert [t for t, _ in rows] == pytest.approx([c["t"] for c in cycles], abs=1e-6)
    ended = [(t, row["TextLog:text"][0]) for t, row in rrd["/loop/log"]]
    assert ended[-1][1] == "session ended STOPPED (end of input)"
    assert ended[-1][0] == pytest.approx(cycles[-1]["t"], abs=1e-6)  # at the last cycle


def test_a_view_file_named_as_the_recording_or_a_folder_is_refused_and_nothing_written(
    viewed_run, tmp_path, capsys
):
    # A review: `--save run.jsonl` overwrote the recording with Rerun data (it was gone), and
    # `--save FOLDER` was an internal error; `demo --record X --save X` wrote both into X.
    import shutil

    record = tmp_path / "run.jsonl"
    shutil.copy(viewed_run[3], record)
    kept = record.read_bytes()
    assert main(["view", str(record), "--save", str(record)]) == 2
    assert "is the recording too" in capsys.readouterr().err and record.read_bytes() == kept
    assert main(["view", str(record), "--save", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "that is a folder" in err
    demo = ["demo", "--seconds", "1", "--plot", ""]
    assert main([*demo, "--record", str(tmp_path / "x"), "--save", str(tmp_path / "x")]) == 2
    assert "is the recording to write too" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
    from armik.config import shipped_config_path

    rig = tmp_path / "my_rig.toml"
    rig.write_text(shipped_config_path("rig.toml").read_text())
    assert main([*demo, "--rig", str(rig), "--save", str(rig)]) == 2
    assert "is the rig file too" in capsys.readouterr().err and rig.read_text().startswith("#")


def test_a_record_with_a_malformed_time_is_skipped_not_an_internal_error(
    viewed_run, tmp_path, capsys
):
    lines = viewed_run[3].read_text().splitlines()
    bad = json.loads(lines[5])
    bad["t"] = "abc"
    path = tmp_path / "bad.jsonl"
    path.write_text("\n".join([*lines[:5], json.dumps(bad), *lines[6:]]) + "\n")
    assert main(["view", str(path), "--save", str(tmp_path / "bad.rrd")]) == 0
    said = capsys.readouterr().out
    assert f"{len(lines) - 3} cycles" in said  # not the header, the end line, nor the bad one
    assert "(left out: 1 without a time 't')" in said


def header_only_recording(path):
    from armik.teleop.recording import RecordingWriter

    with RecordingWriter(path, rig_name="default", rig_path=None, config={}):
        pass
    return path


def test_without_rerun_the_view_is_one_line_exit_2(tmp_path, monkeypatch, capsys):
    """A missing optional library: one line saying how to install it, no traceback."""
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "rerun" else real(name, *a)
    )
    record = header_only_recording(tmp_path / "run.jsonl")
    assert main(["view", str(record), "--save", str(tmp_path / "x.rrd")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "pip install 'armik[view]'" in err


def test_live_view_without_a_display_says_what_to_do(tmp_path, monkeypatch, capsys):
    """No display: one line pointing at --save, exit 2, before the run starts."""
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    assert main(["demo", "--view", "--seconds", "1", "--plot", ""]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--save FILE.rrd" in err


def test_a_one_arm_recording_with_a_two_arm_rig_is_refused_in_one_line(
    viewed_run, tmp_path, capsys
):
    """Nothing would be drawn: exit 2, one line naming --rig."""
    from armik.config import shipped_config_path

    _, _, _, record = viewed_run
    two = shipped_config_path("two_arms.toml")
    assert main(["view", str(record), "--rig", str(two), "--save", str(tmp_path / "x.rrd")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "one-arm recording" in err


def recording_on_rig(path, rig_path):
    from armik.teleop.recording import RecordingWriter

    with RecordingWriter(path, rig_name="mine", rig_path=rig_path, config={}):
        pass
    return path


def test_a_recording_whose_rig_is_gone_is_refused_not_drawn_on_another(
    tmp_path, monkeypatch, capsys
):
    # Before, a recording made on an AX rig ("ax.toml", typed relative) viewed from another folder
    # fell back to the shipped rig without a word: elbow 95.5° drawn as -37.6°.
    record = recording_on_rig(tmp_path / "run.jsonl", "ax.toml")
    monkeypatch.chdir(tmp_path.parent)
    assert main(["view", str(record), "--save", str(tmp_path / "x.rrd")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "ax.toml" in err and "--rig" in err


def test_a_rig_typed_relative_is_found_beside_the_recording(tmp_path, monkeypatch, capsys):
    from armik.config import shipped_config_path

    (tmp_path / "ax.toml").write_text(shipped_config_path("rig-ax12.toml").read_text())
    record = recording_on_rig(tmp_path / "run.jsonl", "ax.toml")
    monkeypatch.chdir(tmp_path.parent)
    assert main(["view", str(record), "--save", str(tmp_path / "x.rrd")]) == 0


def test_a_recording_moved_with_its_rig_finds_the_rig_by_name(tmp_path, monkeypatch, capsys):
    # A review: sessions record the rig's absolute path, and a recording copied to another
    # machine with its rig file beside it was refused: the file was looked for at that path.
    from armik.config import shipped_config_path

    moved = tmp_path / "moved"
    moved.mkdir()
    (moved / "ax.toml").write_text(shipped_config_path("rig-ax12.toml").read_text())
    record = recording_on_rig(moved / "run.jsonl", "/home/alice/rigs/ax.toml")
    assert main(["view", str(record), "--save", str(tmp_path / "x.rrd")]) == 0


def test_a_session_records_its_rig_as_an_absolute_path(tmp_path, monkeypatch):
    from armik.config import shipped_config_path

    (tmp_path / "my.toml").write_text(shipped_config_path("rig.toml").read_text())
    monkeypatch.chdir(tmp_path)
    setup = load_setup("my.toml")  # typed relative, as on the command line
    clock = ManualClock()
    source = MotionSource(MOTIONS["figure8"], clock, duration_s=0.3)
    run_session(setup, source, port_handler=sim_port_handler(chain_from_rig(setup.rig, clock=clock)),
                clock=clock, sleep=clock.advance, record=tmp_path / "run.jsonl")  # fmt: skip
    header, cycles = read_recording(tmp_path / "run.jsonl")
    cycles.close()
    assert header.rig_path == str(tmp_path / "my.toml")


def test_an_end_line_reads_as_one_sentence():
    from armik.view.rerun_view import ended_text

    assert ended_text({"final_state": "STOPPED", "stop_reason": "Ctrl-C"}) == "STOPPED (Ctrl-C)"
    fault = {"final_state": "FAULT", "stop_reason": "servo fault", "fault": "servo ID 4 lost"}
    assert ended_text(fault) == "FAULT: servo ID 4 lost"
    assert ended_text({**fault, "error": "port lost"}) == "FAULT: servo ID 4 lost; then port lost"
    early = {"final_state": None, "stop_reason": None, "fault": None, "error": "no such port"}
    assert ended_text(early) == "before its loop ran: no such port"
