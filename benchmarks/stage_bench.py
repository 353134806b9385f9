"""The teleop loop's IK stage, in pieces, warm and after a gap: where its real-time time goes.

The stage is what the loop does with a fresh target each ENGAGED cycle: the target speed limit
(``TargetLimiter``), the streaming solve (``Solver.update``) and the goals taken in the turn
nearest the last ones. Run back to back (warm caches, as the loop's own virtual-time tests run
it) and with a gap before each cycle, busy-waiting or sleeping the way a loop at 100–250 Hz
idles, which lets other processes (the servo simulator, anything else on the machine) take the
core and its caches. The compiled Wang loop alone (``run_loop``) is timed the same way, so the
table separates what Python costs from what a cold machine costs.

A second table asks *what* makes a cold cycle slow: the compiled loop after gaps that keep this
process busy in different ways — compiled arithmetic in registers (no memory, no system call),
a sweep of 8 MB through the caches (evicting this core's L1/L2 from inside the process), for
lengths from 0.05 to 8 ms. If the slowdown follows the gap's length whatever fills it, what takes
the core's state is outside the process (on a virtual machine: the host's other tenants).
A third table calls the compiled loop through each layer above its machine code (the entry
point, numba's dispatcher, ``loop_result``, ``run_loop``), warm and after a 4 ms sleep: how much
a microsecond of warm Python costs cold.

Run: ``python benchmarks/stage_bench.py [--cycles 600] [--gaps-ms 0 1 4 8]``; the stage's
instruction count, which no load changes: ``valgrind --tool=callgrind python
benchmarks/stage_bench.py --count 200`` minus the same with ``--count 0``, over 200.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import time
from collections.abc import Callable

import numba
import numpy as np

from armik.config import load_body
from armik.kinematics import (
    ArmBody,
    HandTarget,
    JointLimits,
    Solver,
    WangParameters,
    joints_from_posture,
)
from armik.kinematics._fast.chain import ChainState, chain_hand_from_values
from armik.kinematics._fast.frames import Mat, Vec
from armik.kinematics._fast.limits import packed_tables
from armik.kinematics._fast.loop import LOOP, loop_result, run_loop, settings_for
from armik.kinematics._fast.wang1999 import PATH_ROW
from armik.teleop.motions import MOTIONS
from armik.teleop.safety import TargetLimiter


def wait(gap_s: float, sleep: bool) -> None:
    """Idle ``gap_s`` by sleeping or by spinning on the clock."""
    if sleep:
        time.sleep(gap_s)
        return
    end = time.perf_counter() + gap_s
    while time.perf_counter() < end:
        pass


def timed(step: Callable[[int], None], cycles: int, gap_s: float, sleep: bool) -> float:
    """Median µs of ``step(k)`` over ``cycles`` calls, each after a gap."""
    times = []
    for k in range(cycles):
        wait(gap_s, sleep)
        t0 = time.perf_counter_ns()
        step(k)
        times.append(time.perf_counter_ns() - t0)
    return statistics.median(times[cycles // 10 :]) / 1e3


@numba.njit(cache=True)
def _arithmetic(n: int) -> float:
    """``n`` dependent multiply-adds in registers: busy, touching no memory."""
    x = 0.0
    for _ in range(n):
        x = x * 1.0000001 + 1e-9
    return x


@numba.njit(cache=True)
def _sweep(a: np.ndarray) -> float:
    """Read and write one float per 64-byte line of ``a``: every cache line it holds evicted."""
    total = 0.0
    for i in range(0, a.size, 8):
        total += a[i]
        a[i] = total
    return total


def busy_gaps(kernel: Callable[[int], None], cycles: int) -> None:
    """Print the compiled loop's p50 after gaps of compiled arithmetic and of a cache sweep."""
    _arithmetic(10)
    buffer = np.zeros(1_000_000)  # 8 MB: eight times this core's L2
    _sweep(buffer)
    t0 = time.perf_counter()
    _arithmetic(2_000_000)
    per_ms = 2_000_000 / ((time.perf_counter() - t0) * 1e3)
    t0 = time.perf_counter()
    _sweep(buffer)
    sweep_ms = (time.perf_counter() - t0) * 1e3

    def after(gap: Callable[[], object]) -> float:
        times = []
        for k in range(cycles):
            gap()
            t0 = time.perf_counter_ns()
            kernel(k)
            times.append(time.perf_counter_ns() - t0)
        return statistics.median(times[cycles // 10 :]) / 1e3

    print(f"\n{'busy gap before each cycle':>34} {'Wang loop p50':>14}  (µs)")
    print(f"{'none':>34} {after(lambda: None):14.1f}")
    print(f"{f'sweep of 8 MB ({sweep_ms:.1f} ms)':>34} {after(lambda: _sweep(buffer)):14.1f}")
    for ms in (0.05, 0.2, 0.5, 1.0, 2.0, 4.0, 8.0):
        n = int(per_ms * ms)
        print(f"{f'{ms:g} ms of arithmetic':>34} {after(lambda n=n: _arithmetic(n)):14.1f}")


def call_layers(
    state: ChainState,
    wrist: Vec,
    hand: Mat,
    body: ArmBody,
    limits: JointLimits,
    params: WangParameters,
    cycles: int,
) -> None:
    """Print the Wang loop called through each layer above its machine code, warm and cold.

    Its machine code's entry point (numba's compiled wrapper, no type dispatch), numba's
    dispatcher, ``loop_result`` (the stream's call) and ``run_loop``: what each layer of Python
    costs warm, and what the same costs after a 4 ms sleep.
    """
    settings = settings_for(params, "optimization")[1]
    arguments = (
        packed_tables(limits), settings, state.R_h, state.elbow, state.pronation,
        state.wrist_flexion, state.wrist_abduction, wrist, hand, body.upper_arm_m,
        body.forearm_m, np.zeros((0, PATH_ROW)),
    )  # fmt: skip
    dispatcher = LOOP.get()
    entry_point = LOOP.machine_code(arguments)
    if dispatcher is None or entry_point is None:
        print("\n(no compiled loop: numba is off)")
        return
    layers: dict[str, Callable[[int], object]] = {
        "machine code (entry point)": lambda _: entry_point(*arguments),
        "numba dispatcher": lambda _: dispatcher(*arguments),
        "loop_result": lambda _: loop_result(
            state, wrist, hand, body.upper_arm_m, body.forearm_m, limits, params, "optimization"
        ),
        "run_loop": lambda _: run_loop(
            state, wrist, hand, body.upper_arm_m, body.forearm_m, limits, params, "optimization"
        ),
    }
    header = f"{'the Wang loop called through':>28} {'back to back':>13} {'after 4 ms sleep':>17}"
    print(f"\n{header}  (µs)")
    for label, call in layers.items():
        warm = timed(call, cycles, 0.0, False)
        cold = timed(call, cycles, 0.004, True)
        print(f"{label:>28} {warm:13.1f} {cold:17.1f}")


def main() -> None:
    """Print the stage and the compiled loop, warm and after each gap."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=600)
    parser.add_argument("--gaps-ms", type=float, nargs="+", default=[0.0, 1.0, 4.0, 8.0])
    parser.add_argument(
        "--count",
        type=int,
        metavar="N",
        help="only run N stage cycles after 100 warm ones, untimed: for an instruction count "
        "(valgrind --tool=callgrind), minus the same run with --count 0",
    )
    args = parser.parse_args()
    config = load_body()
    body, limits = config.body, config.limits
    motion = MOTIONS["figure8"]
    poses = [motion.pose_at(k / 100.0) for k in range(args.cycles)]
    solver = Solver(body, limits)
    first = solver.solve(HandTarget(poses[0].position_m, poses[0].R_body_hand))
    limiter = TargetLimiter(1.0, 3.0)
    goals = joints_from_posture(first.posture)

    def stage(k: int) -> None:
        nonlocal goals
        pose = poses[k]
        position, frame, _ = limiter.step(pose.position_m, pose.R_body_hand, 0.01)
        joints = joints_from_posture(solver.update(position, frame).posture)
        goals = {j: g + math.remainder(joints[j] - g, 2.0 * math.pi) for j, g in goals.items()}

    if args.count is not None:
        for k in range(1, 101 + args.count):
            stage(k % len(poses))
        return

    state = ChainState.from_posture(first.posture)
    wrist = tuple(poses[0].position_m.tolist())
    hand = chain_hand_from_values(poses[0].R_body_hand.ravel().tolist())

    def kernel(_: int) -> None:
        run_loop(state, wrist, hand, body.upper_arm_m, body.forearm_m, limits, solver.params,
                 "optimization")  # fmt: skip

    print(f"armik IK-stage benchmark — {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    load = os.getloadavg()[0]
    print(f"machine: {os.cpu_count()} CPUs, python {platform.python_version()}, load average "
          f"{load:.2f}; {args.cycles} cycles of the figure-eight per row")  # fmt: skip
    print(f"{'gap before each cycle':>24} {'stage p50':>10} {'Wang loop p50':>14}  (µs)")
    for gap_ms in args.gaps_ms:
        for sleep in (False, True) if gap_ms else (False,):
            gap = gap_ms / 1e3
            label = (
                "none (back to back)"
                if not gap_ms
                else f"{gap_ms:g} ms {'sleep' if sleep else 'spin'}"
            )
            print(f"{label:>24} {timed(stage, args.cycles, gap, sleep):10.1f} "
                  f"{timed(kernel, args.cycles, gap, sleep):14.1f}")  # fmt: skip
    busy_gaps(kernel, args.cycles)
    call_layers(state, wrist, hand, body, limits, solver.params, args.cycles)


if __name__ == "__main__":
    main()
