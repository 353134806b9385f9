"""The simulated rig in a process of its own, serving a pseudo-terminal.

A simulator thread in the control loop's process competes with it for the GIL: dynamixel-sdk
polls the port in a busy loop while it waits for a reply, so the simulator answers late and the
loop misses deadlines (about 4 % at 100 Hz on a 2-core machine, 0 % with the simulator in a
child process). A real rig answers from its own hardware; a child process is the nearest
imitation, and `SimulatorProcess` is what ``armik demo`` and the loop benchmark use.

The child serves until its standard input closes (``--exit-with-parent``), so it ends with its
parent even if the parent is killed. It runs in a session of its own, so a Ctrl-C at the
terminal reaches only the parent, whose exit path still needs the bus to take torque off.

Run as ``python -m armik_hardware.sim.process --rig FILE`` it prints the device path and serves
until SIGINT or SIGTERM (``armik sim`` does the same for any chain).
"""

from __future__ import annotations

import argparse
import os
import select
import subprocess
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType

from armik_hardware.errors import BusError

__all__ = ["SimulatorProcess", "describe_exit", "main"]

#: The child's program. ``-P`` keeps the current directory off its path, so a stray
#: ``armik_hardware.py`` there cannot shadow this package: the child imports the installed one,
#: as the parent did.
_CHILD = "import sys; from armik_hardware.sim.process import main; sys.exit(main())"

START_TIMEOUT_S = 30.0
"""How long the child may take to import, build the rig and open its pty."""


class SimulatorProcess:
    """``python -m armik_hardware.sim.process`` as a child: a rig's servos on a pseudo-terminal.

    Args:
        rig_path: The rig file whose IDs, models and rest posture the simulator imitates.
        baud: Bits per second for wire timing.
        wire_timing: Delay replies by their time on the wire.
        link: Optional symlink to the device, removed when the child stops.
    """

    def __init__(
        self,
        rig_path: str | Path,
        *,
        baud: int = 1_000_000,
        wire_timing: bool = True,
        link: str | Path | None = None,
    ) -> None:
        self.rig_path = Path(rig_path)
        self.baud = baud
        self.wire_timing = wire_timing
        self.link = link
        self._process: subprocess.Popen[str] | None = None
        self._path: str | None = None

    @property
    def device_path(self) -> str:
        """Path of the pty (``/dev/pts/N``); valid after `start`.

        Raises:
            RuntimeError: The simulator is not started.
        """
        if self._path is None:
            raise RuntimeError("SimulatorProcess not started")
        return self._path

    @property
    def exit_code(self) -> int | None:
        """The child's exit status once it has ended on its own (negative: killed by a signal)."""
        return None if self._process is None else self._process.poll()

    def ended(self, wait_s: float = 1.0) -> str | None:
        """How the child ended ("killed by signal 15", "exit 1"), or None if it still runs.

        Waits up to ``wait_s`` first: when the port fails, the dying child may not be reaped yet.
        """
        if self._process is None:
            return None
        try:
            code = self._process.wait(timeout=wait_s)
        except subprocess.TimeoutExpired:
            return None
        return describe_exit(code)

    def start(self, timeout_s: float = START_TIMEOUT_S) -> SimulatorProcess:
        """Start the child and wait until it serves.

        Raises:
            BusError: The child exited or stayed silent instead of printing its device path
                (its own one-line reason is on stderr).
        """
        if self._process is not None:
            return self
        command = [sys.executable, "-P", "-c", _CHILD, "--exit-with-parent"]
        command += ["--rig", str(self.rig_path), "--baud", str(self.baud)]
        if self.wire_timing:
            command.append("--wire-timing")
        if self.link is not None:
            command += ["--link", str(self.link)]
        self._process = process = subprocess.Popen(
            command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
            start_new_session=True,
        )  # fmt: skip
        try:
            assert process.stdout is not None
            ready, _, _ = select.select([process.stdout], [], [], timeout_s)
            line = process.stdout.readline().strip() if ready else ""
        except BaseException:  # Ctrl-C while it starts: it must not outlive us
            self.stop()
            raise
        if not line.startswith("/dev/"):
            self.stop()
            status = describe_exit(process.returncode) if ready else f"silent for {timeout_s:g} s"
            raise BusError(f"the simulated rig did not start ({status})")
        self._path = line
        return self

    def stop(self, timeout_s: float = 5.0) -> None:
        """End the child: close its input, then terminate, then kill."""
        process, self._process, self._path = self._process, None, None
        if process is None:
            return
        if process.stdin is not None:
            process.stdin.close()
        try:
            process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            process.terminate()
            try:
                process.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        if process.stdout is not None:
            process.stdout.close()

    def __enter__(self) -> SimulatorProcess:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()


def describe_exit(code: int | None) -> str:
    """A child's exit status in words: ``"exit 1"``, ``"killed by signal 9"``."""
    if code is not None and code < 0:
        return f"killed by signal {-code}"
    return f"exit {code}"


def _stop_when_stdin_closes(stop: threading.Event) -> None:
    while os.read(sys.stdin.fileno(), 4096):
        pass
    stop.set()


def _announce(device_path: str) -> None:
    sys.stdout.write(device_path + "\n")
    sys.stdout.flush()


def main(argv: Sequence[str] | None = None) -> int:
    """Serve a rig's simulated servos on a pty until stdin closes or SIGINT/SIGTERM."""
    from armik_hardware.rig_toml import load_rig
    from armik_hardware.sim.pty_server import PtyServer, serve_forever
    from armik_hardware.sim.rig_chain import chain_from_rig

    parser = argparse.ArgumentParser(prog="python -m armik_hardware.sim.process")
    parser.add_argument("--rig", required=True, help="rig file (TOML)")
    parser.add_argument("--baud", type=int, default=1_000_000)
    parser.add_argument("--wire-timing", action="store_true")
    parser.add_argument("--link")
    parser.add_argument(
        "--exit-with-parent", action="store_true", help="also stop when stdin closes"
    )
    args = parser.parse_args(argv)
    try:
        chain = chain_from_rig(load_rig(args.rig))
        server = PtyServer(chain, link=args.link, wire_timing=args.wire_timing, baud=args.baud)
        stop = threading.Event()
        if args.exit_with_parent:
            threading.Thread(target=_stop_when_stdin_closes, args=(stop,), daemon=True).start()
        serve_forever(server, on_ready=_announce, stop=stop)
    except BrokenPipeError:  # the parent left before reading the device path: nothing to say
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (BusError, OSError) as err:
        sys.stderr.write(f"armik simulator: {err}\n")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
