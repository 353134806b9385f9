"""The simulated rig in a child process (hardware/sim/process.py), through the real SDK."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from armik_hardware.errors import BusError
from armik_hardware.rig_toml import load_rig
from armik_hardware.sim.process import SimulatorProcess
from dynamixel_sdk import COMM_SUCCESS, PacketHandler, PortHandler

RIG = Path(__file__).resolve().parents[2] / "config" / "rig.toml"


def test_serves_the_rig_and_stops_with_its_link(tmp_path):
    link = tmp_path / "ttyDXL"
    rig = load_rig(RIG)
    with SimulatorProcess(RIG, link=link) as simulator:
        assert simulator.device_path.startswith("/dev/pts/")
        assert os.path.realpath(link) == simulator.device_path
        port = PortHandler(simulator.device_path)
        assert port.openPort()
        ph = PacketHandler(2.0)
        found = {spec.id: ph.ping(port, spec.id) for spec in rig.servos}
        port.closePort()
        assert all(result == COMM_SUCCESS for _, result, _ in found.values()), found
    assert not os.path.lexists(link)
    with pytest.raises(RuntimeError):
        _ = simulator.device_path


def test_a_bad_rig_is_one_error_naming_the_start(tmp_path, capfd):
    bad = tmp_path / "rig.toml"
    bad.write_text("[bus]\nbaud = 'fast'\n")
    with pytest.raises(BusError, match="did not start"):
        SimulatorProcess(bad).start()
    err = capfd.readouterr().err
    assert "Traceback" not in err
    assert err.strip().startswith("armik simulator:") and len(err.strip().splitlines()) == 1


def test_the_child_ends_when_its_parent_is_killed(process_gone):
    # A parent killed outright cannot stop its simulator: the child sees its stdin close.
    code = (
        "import sys, time\n"
        "from armik_hardware.sim.process import SimulatorProcess\n"
        f"s = SimulatorProcess({str(RIG)!r}).start()\n"
        "print(s._process.pid, flush=True)\n"
        "time.sleep(60)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert parent.stdout is not None
        child = int(parent.stdout.readline())
        os.kill(child, 0)  # it runs
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=10)
        assert process_gone(child), "the simulator outlived its parent"
    finally:
        if parent.poll() is None:
            parent.kill()
        if "child" in locals() and not process_gone(child, 0.0):
            os.kill(child, signal.SIGKILL)


def test_the_child_imports_this_package_not_one_in_the_current_directory(tmp_path, monkeypatch):
    (tmp_path / "armik_hardware.py").write_text("raise SystemExit('the wrong package')\n")
    monkeypatch.chdir(tmp_path)
    simulator = SimulatorProcess(RIG)
    with simulator:
        assert simulator.start() is simulator  # a second start is the same child
        assert simulator.device_path.startswith("/dev/pts/")
        assert simulator.exit_code is None


def test_ctrl_c_while_the_child_starts_stops_it(monkeypatch, process_gone):
    import select

    started = []
    real_popen = subprocess.Popen

    def popen(*args, **kwargs):
        started.append(real_popen(*args, **kwargs))
        return started[-1]

    def interrupted(*args):
        raise KeyboardInterrupt

    monkeypatch.setattr(subprocess, "Popen", popen)
    monkeypatch.setattr(select, "select", interrupted)
    with pytest.raises(KeyboardInterrupt):
        SimulatorProcess(RIG).start()
    assert started and process_gone(started[0].pid)
