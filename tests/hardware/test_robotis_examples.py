"""ROBOTIS' own Protocol 1.0 example programs, unmodified, against ``armik sim --protocol 1.0``.

The programs are DynamixelSDK's ``python/tests/protocol1_0/{ping,read_write,sync_write,
bulk_read}.py``. They are not shipped with the ``dynamixel-sdk`` wheel and armik does not copy
them (and tests never touch the network), so this test runs when ``ARMIK_DXL_SDK_DIR`` names a
DynamixelSDK checkout and is skipped otherwise::

    git clone https://github.com/ROBOTIS-GIT/DynamixelSDK /tmp/DynamixelSDK
    ARMIK_DXL_SDK_DIR=/tmp/DynamixelSDK pytest tests/hardware/test_robotis_examples.py

Each program runs as written, in a child process: its port name (``COM16``/``/dev/ttyUSB0``)
is redirected to the simulator's pty by wrapping ``PortHandler.__init__`` before the program is
executed with ``runpy``, and its keyboard (``getch`` reads a raw tty) is a pseudo-terminal this
test types into when the program asks "Press any key". The simulated servos are X series with
Protocol_Type 1 at 57 600 baud, IDs 1 and 2, answering only at that rate: the programs' own
control-table addresses (64, 116, 132) are X-series ones.
"""

from __future__ import annotations

import os
import select
import subprocess
import sys
import termios
import time
from pathlib import Path

import pytest
from armik_hardware.sim import PtyServer, make_chain
from armik_hardware.sim.box import set_chain_baud

SDK_DIR = os.environ.get("ARMIK_DXL_SDK_DIR", "")
EXAMPLES = Path(SDK_DIR) / "python" / "tests" / "protocol1_0"

pytestmark = pytest.mark.skipif(
    not (EXAMPLES / "ping.py").is_file(),
    reason="set ARMIK_DXL_SDK_DIR to a DynamixelSDK checkout to run ROBOTIS' P1.0 examples",
)

# Runs the example unmodified: only the device name its PortHandler is given is replaced.
_LAUNCH = (
    "import os, runpy, sys\n"
    "import dynamixel_sdk.port_handler as ph\n"
    "_init = ph.PortHandler.__init__\n"
    "ph.PortHandler.__init__ = lambda self, name: _init(self, os.environ['ARMIK_SIM_DEVICE'])\n"
    "runpy.run_path(sys.argv[1], run_name='__main__')\n"
)


def _raw(master: int) -> bool:
    # getch() puts the tty in raw mode (flushing pending input) before it reads: type only then.
    return not termios.tcgetattr(master)[3] & termios.ICANON


def run_example(
    name: str, device: str, keys: int, timeout_s: float = 30.0
) -> tuple[int | None, str]:
    """Run one example; answer its first `keys` "Press any key" prompts, then press ESC."""
    master, slave = os.openpty()
    env = dict(os.environ, ARMIK_SIM_DEVICE=device)
    child = subprocess.Popen(
        [sys.executable, "-u", "-c", _LAUNCH, str(EXAMPLES / name)],
        stdin=slave, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env,
    )  # fmt: skip
    os.close(slave)
    out, pressed = b"", 0
    deadline = time.monotonic() + timeout_s
    assert child.stdout is not None
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([child.stdout], [], [], 0.1)
            if ready:
                chunk = os.read(child.stdout.fileno(), 65536)
                if not chunk:
                    break
                out += chunk
            if out.count(b"Press any key to continue") > pressed and _raw(master):
                os.write(master, b"a" if pressed < keys else b"\x1b")
                pressed += 1
        try:
            code = child.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            code = None  # still running: reported with its output below
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        os.close(master)
    return code, out.decode(errors="replace")


@pytest.fixture
def device():
    chain = make_chain([1, 2], protocol=1.0)
    set_chain_baud(chain, 57_600)
    with PtyServer(chain) as server:
        yield server.device_path, chain


def test_ping(device):
    code, out = run_example("ping.py", device[0], 0)
    assert code == 0, out
    assert "[ID:001] ping Succeeded. Dynamixel model number : 1020" in out


def test_read_write(device):
    path, chain = device
    code, out = run_example("read_write.py", path, 2)
    assert code == 0, out
    assert "Dynamixel has been successfully connected" in out
    lines = [line for line in out.splitlines() if line.startswith("[ID:001] GoalPos")]
    # It waits until each goal is reached (within 20 ticks): 10, then 4000.
    last_to = {
        goal: line for line in lines for goal in ("010", "4000") if f"GoalPos:{goal} " in line
    }
    assert abs(int(last_to["010"].rsplit(":", 1)[1]) - 10) <= 20
    assert abs(int(last_to["4000"].rsplit(":", 1)[1]) - 4000) <= 20
    assert chain.servo(1).read("Torque_Enable") == 0  # it turns torque off at ESC


def test_sync_write(device):
    path, chain = device
    code, out = run_example("sync_write.py", path, 1)
    assert code == 0, out
    assert "Dynamixel#1 has been successfully connected" in out
    assert "Dynamixel#2 has been successfully connected" in out
    assert abs(chain.servo(1).read("Present_Position") - 100) <= 20
    assert abs(chain.servo(2).read("Present_Position") - 100) <= 20


@pytest.mark.xfail(
    strict=True,
    reason="dynamixel-sdk 4.1.0: GroupBulkRead.txPacket passes Protocol1PacketHandler.bulkReadTx "
    "one argument too many (TypeError); older copies of bulk_read.py are Python 2 (a print "
    "statement). armik's bus sends the P1.0 bulk read itself (ServoIO.sync_read).",
)
def test_bulk_read(device):
    if not (EXAMPLES / "bulk_read.py").is_file():
        pytest.skip("no bulk_read.py in this checkout")
    code, out = run_example("bulk_read.py", device[0], 1)
    assert code == 0, out
