"""`armik demo`, the README's main command, as a newcomer runs it."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest


def demo(*args: str, **popen) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "armik.cli", "demo", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **popen,
    )  # fmt: skip


def simulator_children(process: subprocess.Popen[str], timeout_s: float = 60.0) -> list[int]:
    """The demo's child processes (its simulator), once it has started one."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        time.sleep(0.2)
        found = subprocess.run(["pgrep", "-P", str(process.pid)], capture_output=True)
        if found.stdout.split():
            return [int(pid) for pid in found.stdout.split()]
    raise AssertionError("no simulator child started")


class StderrWatch:
    """Reads a running process's stderr in a thread, so a test can wait for a status line."""

    def __init__(self, process: subprocess.Popen[str]) -> None:
        self.process, self.lines = process, []
        self._seen = threading.Event()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        assert self.process.stderr is not None
        for line in self.process.stderr:
            self.lines.append(line)
            if line.startswith(("ALIGNING", "ENGAGED")):
                self._seen.set()

    def wait_for_the_loop(self, timeout_s: float = 60.0) -> None:
        """Until the loop prints its first status line (on a busy machine, start-up is slow)."""
        assert self._seen.wait(timeout_s), "".join(self.lines)

    def finish(self, timeout_s: float = 60.0) -> tuple[str, str]:
        """Wait for the process; its whole stdout and stderr."""
        assert self.process.stdout is not None
        out = self.process.stdout.read()
        self.process.wait(timeout_s)
        self._thread.join(timeout_s)
        return out, "".join(self.lines)


def test_demo_runs_the_motion_and_writes_the_plot(tmp_path):
    plot = tmp_path / "demo.png"
    record = tmp_path / "demo.jsonl"
    process = demo("--seconds", "3", "--plot", str(plot), "--record", str(record))
    out, err = process.communicate(timeout=120)
    assert process.returncode == 0, err
    assert "Traceback" not in err and "ERROR" not in err
    assert "STOPPED: end of input" in out
    assert re.search(r"simulated bus: /dev/pts/\d+", out)
    cycles = re.search(r"cycles\s+(\d+) in", out)
    assert cycles and int(cycles.group(1)) > 100
    assert re.search(r"IK not converged\s+0\b", out)
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(record.read_text().splitlines()) > 100


def test_ctrl_c_stops_the_demo_cleanly_and_ends_its_simulator(tmp_path, process_gone):
    # As a terminal does: SIGINT to the demo's whole process group.
    process = demo("--seconds", "60", "--plot", str(tmp_path / "p.png"), start_new_session=True)
    try:
        children = simulator_children(process)
        watch = StderrWatch(process)
        watch.wait_for_the_loop()
        time.sleep(1.0)  # connected, torque on, following
        os.killpg(process.pid, signal.SIGINT)
        out, err = watch.finish()
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, err
    assert "STOPPED: Ctrl-C" in out
    assert "Traceback" not in err and "ERROR" not in err, err
    assert all(process_gone(pid) for pid in children)


@pytest.mark.parametrize(
    ("death", "how"),
    [(signal.SIGKILL, "killed by signal 9"), (signal.SIGTERM, "exit 0")],  # it stops on SIGTERM
    ids=["SIGKILL", "SIGTERM"],
)
def test_a_simulator_that_dies_is_one_line_naming_it_after_the_summary(tmp_path, death, how):
    process = demo("--seconds", "60", "--plot", str(tmp_path / "p.png"))
    try:
        children = simulator_children(process)
        watch = StderrWatch(process)
        watch.wait_for_the_loop()
        time.sleep(1.0)
        os.kill(children[0], death)
        out, err = watch.finish()
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 1, err
    assert "FAULT" in out and "cycles" in out  # the summary is still printed
    assert "Traceback" not in err and "internal error" not in err, err
    last = err.strip().splitlines()[-1]
    assert last == (
        f"armik: the simulated rig stopped ({how}): the bus is gone, no servo can answer"
    ), err


def test_the_demo_plot_title_says_when_the_run_ended_badly():
    # A plot of a servo fault looked like a motion that simply ended (a review finding).
    from armik.teleop.command import demo_title
    from armik.teleop.states import LoopState, LoopSummary

    assert (
        demo_title("figure8", LoopSummary(final_state=LoopState.STOPPED)) == "armik demo: figure8"
    )
    fault = LoopSummary(final_state=LoopState.FAULT, stop_reason="port lost", fault="gone")
    assert demo_title("figure8", fault) == "armik demo: figure8 — ended FAULT: port lost"
    both = LoopSummary(arms={"left": LoopSummary(), "right": LoopSummary()}, after_stop="stuck")
    assert demo_title("wave", both) == "armik demo: wave (both arms) — the arm did not get to rest"


def test_view_and_save_without_a_display_write_the_file_and_say_the_window_could_not_open(
    tmp_path,
):
    # Before, `--view --save run.rrd` over SSH refused to run, telling the user to use --save.
    pytest.importorskip("rerun", reason="rerun-sdk is in the test and view extras")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    saved = tmp_path / "run.rrd"
    process = demo("--view", "--save", str(saved), "--seconds", "1", "--plot", "", env=env)
    out, err = process.communicate(timeout=180)
    assert process.returncode == 0, err
    warnings = [line for line in err.splitlines() if "WARNING" in line]
    assert len(warnings) == 1 and f"the view goes to {saved} only" in warnings[0]
    assert saved.stat().st_size > 10_000 and f"view: {saved} (" in out


def test_the_demo_mirrors_its_motion_for_a_left_rig_and_refuses_two_arms_on_one(tmp_path):
    # A review: a one-arm left rig was fed the right hand's motion (a reach across its body,
    # held in 244 of 1002 cycles), and --two-arms with a one-arm --rig ran one arm, exit 0.
    from armik.config import shipped_config_path
    from armik.errors import UsageError
    from armik.teleop.command import _demo_sources
    from armik.teleop.motions import MOTIONS
    from armik.teleop.sources import MotionSource

    rig = shipped_config_path("rig.toml")
    left = tmp_path / "left.toml"
    left.write_text(Path(rig).read_text().replace('\nside = "right"', '\nside = "left"', 1))
    motion, clock = MOTIONS["figure8"], (lambda: 0.0)
    source, bindings = _demo_sources(left, MotionSource(motion, clock), motion, 5.0, False)
    pose, right = source.poll(), motion.pose_at(0.0)
    assert bindings == [] and pose is not None
    np.testing.assert_allclose(pose.position_m, right.position_m * [-1.0, 1.0, 1.0])
    right_source = MotionSource(motion, clock)
    assert _demo_sources(rig, right_source, motion, 5.0, False) == (right_source, [])
    with pytest.raises(UsageError, match="has one arm"):
        _demo_sources(rig, right_source, motion, 5.0, True)
