"""Benchmark of the whole teleoperation loop against the simulated rig.

The simulator runs in its own process (`armik_hardware.sim.process.SimulatorProcess`, as
``armik demo`` uses: replies delayed by their bytes on the wire at 1 Mbps plus the return
delay), as a real servo chain would be, and the loop drives it through the real dynamixel-sdk
over the pseudo-terminal with a built-in motion.
For each target rate: achieved rate, deadline misses, per-stage timing (the IK stage over the
cycles that ran the IK: the start-up move's cycles cost next to nothing) and the pose-in →
goal-written latency. Target: 200 Hz sustained with < 1 % missed deadlines.

Run: ``python benchmarks/loop_bench.py [--seconds 8] [--rates 100 200 500]``
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import time
from typing import Any

from armik_hardware.sim.process import SimulatorProcess

from armik.teleop.motions import MOTIONS
from armik.teleop.session import load_setup, run_session
from armik.teleop.sources import MotionSource
from armik.teleop.stats import CycleStats


def run_rate(
    rate_hz: float, seconds: float, port: str, method: str | None = None
) -> dict[str, Any]:
    """One loop run at ``rate_hz`` for ``seconds`` of engaged motion (the rig's method if None)."""
    setup = load_setup(port=port)
    teleop = dataclasses.replace(
        setup.teleop, rate_hz=rate_hz, align_min_s=0.5, method=method or setup.teleop.method
    )
    source = MotionSource(MOTIONS["figure8"], time.monotonic, duration_s=seconds)
    summary = run_session(setup, source, teleop=teleop)
    stats = summary.stats
    source = CycleStats.percentiles_ms(stats.durations["input"])
    ik = CycleStats.percentiles_ms(stats.solving)  # the cycles that solved, not those aligning
    write = CycleStats.percentiles_ms(stats.durations["write"])
    read = CycleStats.percentiles_ms(stats.durations["read"])
    latency = CycleStats.percentiles_ms(stats.latencies)
    return {
        "method": teleop.method,
        "target": rate_hz,
        "achieved": summary.rate_hz,
        "misses": summary.deadline_misses,
        "cycles": summary.cycles,
        "input50": source[0],
        "ik50": ik[0],
        "write50": write[0],
        "read50": read[0],
        "read99": read[1],
        "lat50": latency[0],
        "lat99": latency[1],
        "state": summary.final_state.value,
    }


def main() -> None:
    """Run every rate and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=8.0, help="run length per rate")
    parser.add_argument("--rates", type=float, nargs="+", default=[100.0, 200.0, 500.0])
    parser.add_argument(
        "--methods",
        nargs="+",
        choices=["optimization", "rules", "middle", "human"],
        help="IK methods to run, each at every rate, interleaved (default: the rig's)",
    )
    args = parser.parse_args()
    print(f"armik loop benchmark — {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    print(f"machine: {os.cpu_count()} CPUs, python {platform.python_version()}; simulator in a "
          "child process, 1 Mbps wire timing, figure-eight motion")  # fmt: skip
    setup = load_setup()
    with SimulatorProcess(setup.rig_path, baud=setup.rig.bus.baud) as simulator:
        rows = [
            run_rate(rate, args.seconds, simulator.device_path, method)
            for rate in args.rates
            for method in (args.methods or [None])
        ]
    header = (
        f"{'method':>12} {'target Hz':>9} {'achieved':>9} {'missed':>8} {'input p50':>9} "
        f"{'IK p50':>7} {'write p50':>9} "
        f"{'read p50':>8} {'read p99':>8} {'in→cmd p50':>10} {'p99':>6}  (ms)"
    )
    print(header)
    print("-" * len(header))
    for row in rows:
        share = 100.0 * row["misses"] / row["cycles"] if row["cycles"] else 0.0
        print(
            f"{row['method']:>12} {row['target']:9.0f} {row['achieved']:9.1f} {share:7.2f}% "
            f"{row['input50']:9.2f} {row['ik50']:7.2f} "
            f"{row['write50']:9.2f} {row['read50']:8.2f} {row['read99']:8.2f} "
            f"{row['lat50']:10.2f} {row['lat99']:6.2f}"
        )


if __name__ == "__main__":
    main()
