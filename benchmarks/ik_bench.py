"""IK speed, success and human-limit table: armik's Wang (1999) solver against generic IK peers.

Two workloads, every contender on the same inputs:

* **cold** — N reachable hand poses (forward kinematics of seeded random postures inside armik's
  human limits), each solved from the rest posture (arm hanging, DESIGN.md);
* **stream** — a smooth in-limit joint trajectory mapped by forward kinematics to hand poses 5 ms
  apart (peak hand speed under 1 m/s and 3 rad/s), each solved warm from the contender's previous
  answer, as the teleoperation loop does.

Contenders: armik ``optimization``, ``rules``, ``middle`` and ``optimization`` with
``adaptive_steps=True``; the damped-least-squares baseline (``armik.kinematics.dls``); ikpy (a
``Chain`` of the same 7 joints built here, full pose target, ``orientation_mode="all"``, link bounds
= ``DLS_JOINT_BOXES``, ikpy's defaults otherwise); scipy ``least_squares`` (7 joints, bounds =
``DLS_JOINT_BOXES``, residual = position error in metres and orientation error as a rotation vector
in radians, 2-point finite differences, scipy's default tolerances). Every answer is judged the
same way, outside the timed region: armik's forward kinematics for success (within 1 mm and 0.5°)
and armik's human limits (``JointLimits.check``) for violations, whatever bounds the contender
itself knew.

scipy runs ``method="dogbox"`` by default: its default ``trf`` stalls on this redundant (6
residuals, 7 joints) bounded problem, often running to ``max_nfev`` = 700 (measured on 2 cores:
cold median 49 ms, p99 1.1 s; streaming p95 1.1 s even from a warm start 2 mm away), which also
pushes the full run past 8 minutes. ``--scipy-method trf`` measures it anyway.

Timing is ``perf_counter_ns`` around one call from raw inputs (position (3,) + hand matrix (3, 3))
to the contender's answer: for armik that includes building the ``HandTarget`` (its validation),
for ikpy building the 4×4 frame, for scipy building the residual. The contenders are interleaved
target by target (a seeded random order per pose) so that load from other processes, and warm
caches left by the previous contender, fall on all of them alike;
every pass is repeated (``--cold-repeats``, default 1; ``--stream-repeats``, default 3) and each
solve's time is the median of its repeats (the answers are deterministic).

Run: ``python benchmarks/ik_bench.py`` (1000 targets + 1000 stream poses, about 2 minutes on
2 cores), ``--quick`` (100 + 100, well under a minute), ``--targets N``, ``--poses N``,
``--seed S``. Needs ``pip install -e '.[bench]'`` for the ikpy row (skipped with a note when ikpy
is missing).
"""

from __future__ import annotations

import argparse
import datetime as dt
import math
import os
import platform
import subprocess
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import scipy
from numpy.typing import NDArray
from scipy.optimize import least_squares

from armik.config import load_body
from armik.kinematics.body import ArmBody
from armik.kinematics.dls import DLS_JOINT_BOXES, solve_dls
from armik.kinematics.frames import angle_between_rotations, rot_x, rot_y, rot_z
from armik.kinematics.frames import rotvec_from_matrix as rotvec
from armik.kinematics.limits import JointLimits
from armik.kinematics.posture import (
    HAND_FROM_GAPS,
    JOINT_NAMES,
    AnatomicalAngles,
    ArmPosture,
    forward_kinematics,
    joints_from_posture,
    posture_from_anatomical,
    posture_from_joints,
    rest_posture,
)
from armik.kinematics.sampling import random_inlimit_postures
from armik.kinematics.solver import HandTarget, solve, warm_up
from armik.kinematics.streaming import StreamingSolver
from armik.kinematics.wang1999 import WangParameters
from armik.kinematics.wang_loop import LOOP

FloatArray = NDArray[np.float64]

POSITION_TOLERANCE_M = 1e-3
ORIENTATION_TOLERANCE_RAD = math.radians(0.5)
STREAM_DT_S = 0.005
MAX_HAND_SPEED_M_S = 1.0
MAX_HAND_SPEED_RAD_S = 3.0

LOW = np.array([DLS_JOINT_BOXES[name][0] for name in JOINT_NAMES])
HIGH = np.array([DLS_JOINT_BOXES[name][1] for name in JOINT_NAMES])


@dataclass(frozen=True, slots=True)
class Pose:
    """A hand target: wrist centre (3,), metres, and hand frame [u, v, w] (3, 3), body frame."""

    position_m: FloatArray
    hand: FloatArray

    @property
    def hand_gaps(self) -> FloatArray:
        """The hand frame in the joint chain's column order [dorsal, radial, proximal]."""
        return self.hand @ HAND_FROM_GAPS.T


@dataclass(frozen=True, slots=True)
class Contender:
    """One IK method as the benchmark drives it.

    ``solve(pose, start)`` is the timed call and returns the method's native answer; the other
    callables convert outside the timed region. ``start`` is whatever the method warm-starts from.
    """

    label: str
    solve: Callable[[Pose, Any], Any]
    start_from: Callable[[ArmPosture], Any]
    next_start: Callable[[Any], Any]
    posture_of: Callable[[Any], ArmPosture]
    iterations_of: Callable[[Any], int] | None = None


@dataclass(slots=True)
class Tally:
    """Per-solve measurements of one contender on one workload."""

    times_ns: list[list[int]]
    success: list[bool]
    limits_ok: list[bool]
    iterations: list[int]


# --- workloads -----------------------------------------------------------------------------------


def pose_of(posture: ArmPosture, body: ArmBody) -> Pose:
    points = forward_kinematics(posture, body)
    return Pose(points.wrist, points.R_shoulder_hand)


# Centre, amplitude (deg) and base frequency (Hz) of each anatomical angle of the stream:
# plane of elevation, elevation, axial rotation, elbow, pronation, wrist extension, adduction.
_STREAM_CENTRE_DEG = (50.0, 65.0, 10.0, 75.0, 10.0, -5.0, 5.0)
_STREAM_AMPLITUDE_DEG = (35.0, 25.0, 30.0, 35.0, 40.0, 15.0, 8.0)
_STREAM_FREQUENCY_HZ = (0.13, 0.21, 0.17, 0.29, 0.37, 0.43, 0.31)


def _sinusoid_postures(phases: FloatArray, time_scale: float, count: int) -> list[ArmPosture]:
    t = np.arange(count) * STREAM_DT_S * time_scale
    centre = np.radians(_STREAM_CENTRE_DEG)[:, None]
    amplitude = np.radians(_STREAM_AMPLITUDE_DEG)[:, None]
    omega = 2.0 * math.pi * np.array(_STREAM_FREQUENCY_HZ)[:, None]
    angles = centre + amplitude * np.sin(omega * t[None, :] + phases[:, None])
    return [posture_from_anatomical(AnatomicalAngles(*column)) for column in angles.T.tolist()]


def peak_speeds(poses: Sequence[Pose]) -> tuple[float, float]:
    """Largest hand speed between consecutive poses: (m/s, rad/s)."""
    linear = max(
        float(np.linalg.norm(b.position_m - a.position_m))
        for a, b in zip(poses, poses[1:], strict=False)
    )
    angular = max(
        angle_between_rotations(a.hand, b.hand) for a, b in zip(poses, poses[1:], strict=False)
    )
    return linear / STREAM_DT_S, angular / STREAM_DT_S


def stream_trajectory(
    body: ArmBody, limits: JointLimits, rng: np.random.Generator, count: int
) -> tuple[list[ArmPosture], list[Pose]]:
    """A smooth in-limit posture trajectory (sum of sinusoids in anatomical angles) and its poses.

    Time is scaled so the hand's peak speed stays at 90% of the stricter of 1 m/s and 3 rad/s;
    phases are redrawn until every posture is inside the human limits.
    """
    for _ in range(200):
        phases = rng.uniform(0.0, 2.0 * math.pi, 7)
        time_scale = 1.0
        for _ in range(6):  # the covered stretch changes with the scale: settle it
            postures = _sinusoid_postures(phases, time_scale, count)
            poses = [pose_of(p, body) for p in postures]
            linear, angular = peak_speeds(poses)
            ratio = max(linear / MAX_HAND_SPEED_M_S, angular / MAX_HAND_SPEED_RAD_S)
            if 0.85 <= ratio <= 0.9:
                break
            time_scale *= 0.9 / ratio
        if ratio <= 0.9 + 1e-9 and all(limits.check(p).ok for p in postures):
            return postures, poses
    raise RuntimeError("no in-limit stream trajectory found; widen the search or the limits")


# --- contenders ----------------------------------------------------------------------------------


def joints_of(posture: ArmPosture) -> FloatArray:
    joints = joints_from_posture(posture)
    return np.array([joints[name] for name in JOINT_NAMES])


def posture_of_joints(q: FloatArray) -> ArmPosture:
    return posture_from_joints(
        dict(zip(JOINT_NAMES, np.asarray(q, dtype=float).tolist(), strict=True))
    )


def armik_contender(
    label: str, method: str, params: WangParameters, body: ArmBody, limits: JointLimits
) -> Contender:
    def run(pose: Pose, start: ArmPosture) -> Any:
        target = HandTarget(pose.position_m, pose.hand)
        return solve(target, start, body=body, limits=limits, method=method, params=params)

    return Contender(
        label,
        run,
        start_from=lambda posture: posture,
        next_start=lambda result: result.posture,
        posture_of=lambda result: result.posture,
        iterations_of=lambda result: result.iterations,
    )


def armik_stream_contender(
    label: str, method: str, params: WangParameters, body: ArmBody, limits: JointLimits
) -> Contender:
    """armik's streaming API: one ``StreamingSolver`` per pass, fed raw poses."""
    current: list[StreamingSolver] = []

    def start_from(posture: ArmPosture) -> StreamingSolver:
        current[:] = [StreamingSolver(body, limits, method=method, params=params, posture=posture)]
        return current[0]

    return Contender(
        label,
        lambda pose, stream: stream.update(pose.position_m, pose.hand),
        start_from=start_from,
        next_start=lambda result: current[0],
        posture_of=lambda result: result.posture,
        iterations_of=lambda result: result.iterations,
    )


def dls_contender(body: ArmBody) -> Contender:
    return Contender(
        "DLS baseline (armik.dls)",
        lambda pose, start: solve_dls(pose.position_m, pose.hand, start, body),
        start_from=lambda posture: posture,
        next_start=lambda result: result.posture,
        posture_of=lambda result: result.posture,
        iterations_of=lambda result: result.iterations,
    )


def chain_pose(q: FloatArray, body: ArmBody) -> tuple[FloatArray, FloatArray]:
    """Wrist (3,) and gaps hand frame (3, 3) of joint vector q: the chain of ``armik.dls``."""
    humerus = rot_x(q[0]) @ rot_y(-q[1]) @ rot_z(q[2])
    elbow = humerus @ rot_x(q[3])
    wrist = -body.upper_arm_m * humerus[:, 2] - body.forearm_m * elbow[:, 2]
    return wrist, elbow @ rot_z(q[4]) @ rot_y(q[5]) @ rot_x(q[6])


def inside_boxes(q: FloatArray, margin: float = 1e-3) -> FloatArray:
    """q moved at least ``margin`` inside the joint boxes (a start on a bound stalls trf)."""
    return np.clip(q, LOW + margin, HIGH - margin)


def scipy_contender(body: ArmBody, method: str) -> Contender:
    def run(pose: Pose, start: FloatArray) -> Any:
        target_position, target_gaps = pose.position_m, pose.hand_gaps

        def residual(q: FloatArray) -> FloatArray:
            wrist, hand_gaps = chain_pose(q, body)
            return np.concatenate([wrist - target_position, rotvec(hand_gaps @ target_gaps.T)])

        return least_squares(residual, inside_boxes(start), bounds=(LOW, HIGH), method=method).x

    return Contender(
        f"scipy least_squares ({method})",
        run,
        start_from=joints_of,
        next_start=lambda q: q,
        posture_of=posture_of_joints,
    )


def ikpy_chain(body: ArmBody) -> Any:
    """The same 7-DOF arm as an ikpy ``Chain``; its end frame is the gaps hand frame."""
    from ikpy.chain import Chain
    from ikpy.link import OriginLink, URDFLink

    x_axis, y_axis, z_axis = [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]
    # (joint, origin translation in the parent frame, rotation axis); shoulder_abduction turns
    # about −Y′, the elbow sits at −z of the humerus frame, the wrist at −z of the forearm frame.
    spec = (
        ("shoulder_flexion", [0.0, 0.0, 0.0], x_axis),
        ("shoulder_abduction", [0.0, 0.0, 0.0], [0.0, -1.0, 0.0]),
        ("shoulder_rotation", [0.0, 0.0, 0.0], z_axis),
        ("elbow_flexion", [0.0, 0.0, -body.upper_arm_m], x_axis),
        ("forearm_pronation", [0.0, 0.0, -body.forearm_m], z_axis),
        ("wrist_flexion", [0.0, 0.0, 0.0], y_axis),
        ("wrist_abduction", [0.0, 0.0, 0.0], x_axis),
    )
    links = [OriginLink()]
    links += [
        URDFLink(name, origin, [0.0, 0.0, 0.0], rotation=axis, bounds=DLS_JOINT_BOXES[name])
        for name, origin, axis in spec
    ]
    links.append(URDFLink("hand", [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], joint_type="fixed"))
    return Chain(links, active_links_mask=[False] + [True] * 7 + [False], name="armik_arm")


def ikpy_contender(body: ArmBody) -> Contender:
    chain = ikpy_chain(body)

    def run(pose: Pose, start: FloatArray) -> Any:
        return chain.inverse_kinematics(
            pose.position_m, pose.hand_gaps, orientation_mode="all", initial_position=start
        )

    # Self-check: the ikpy chain's forward kinematics is armik's.
    probe = posture_of_joints(np.array([0.3, 0.4, -0.2, 0.9, 0.5, -0.3, 0.1]))
    frame = chain.forward_kinematics([0.0, *joints_of(probe), 0.0])
    expected = pose_of(probe, body)
    if not (
        np.allclose(frame[:3, 3], expected.position_m, atol=1e-12)
        and np.allclose(frame[:3, :3], expected.hand_gaps, atol=1e-12)
    ):
        raise RuntimeError("the ikpy chain does not match armik's forward kinematics")
    return Contender(
        "ikpy (Chain, orientation all)",
        run,
        start_from=lambda posture: np.array([0.0, *joints_of(posture), 0.0]),
        next_start=lambda full: full,
        posture_of=lambda full: posture_of_joints(np.asarray(full)[1:8]),
    )


# --- measurement ---------------------------------------------------------------------------------


def judge(posture: ArmPosture, pose: Pose, body: ArmBody) -> bool:
    points = forward_kinematics(posture, body)
    return (
        float(np.linalg.norm(points.wrist - pose.position_m)) <= POSITION_TOLERANCE_M
        and angle_between_rotations(points.R_shoulder_hand, pose.hand) <= ORIENTATION_TOLERANCE_RAD
    )


def interleaving(count: int, seed: int) -> Iterator[list[int]]:
    """An endless series of seeded random orders of ``count`` contenders, one per pose.

    Random rather than rotating: in a rotation every contender always follows the same
    neighbour, and one that follows its own kind (two armik rows) finds the caches warm.
    """
    rng = np.random.default_rng(seed)
    while True:
        yield rng.permutation(count).tolist()


def run_cold(
    contenders: Sequence[Contender],
    poses: Sequence[Pose],
    start: ArmPosture,
    repeats: int,
    body: ArmBody,
    limits: JointLimits,
    seed: int,
) -> list[Tally]:
    """Every pose from ``start``, contenders interleaved per pose (``interleaving`` order)."""
    tallies = [Tally([[] for _ in poses], [], [], []) for _ in contenders]
    starts = [c.start_from(start) for c in contenders]
    answers: list[list[Any]] = [[None] * len(poses) for _ in contenders]
    order = interleaving(len(contenders), seed)
    for _ in range(repeats):
        for i, pose in enumerate(poses):
            for j in next(order):
                t0 = time.perf_counter_ns()
                answer = contenders[j].solve(pose, starts[j])
                tallies[j].times_ns[i].append(time.perf_counter_ns() - t0)
                answers[j][i] = answer
    for contender, tally, found in zip(contenders, tallies, answers, strict=True):
        record(contender, tally, found, poses, body, limits)
    return tallies


def run_stream(
    contenders: Sequence[Contender],
    poses: Sequence[Pose],
    first: ArmPosture,
    repeats: int,
    body: ArmBody,
    limits: JointLimits,
    seed: int,
) -> list[Tally]:
    """The poses in order, each contender warm-started from its own previous answer."""
    tallies = [Tally([[] for _ in poses], [], [], []) for _ in contenders]
    answers: list[list[Any]] = [[None] * len(poses) for _ in contenders]
    order = interleaving(len(contenders), seed)
    for _ in range(repeats):
        starts = [c.start_from(first) for c in contenders]
        for i, pose in enumerate(poses):
            for j in next(order):
                t0 = time.perf_counter_ns()
                answer = contenders[j].solve(pose, starts[j])
                tallies[j].times_ns[i].append(time.perf_counter_ns() - t0)
                answers[j][i] = answer
                starts[j] = contenders[j].next_start(answer)
    for contender, tally, found in zip(contenders, tallies, answers, strict=True):
        record(contender, tally, found, poses, body, limits)
    return tallies


def record(
    contender: Contender,
    tally: Tally,
    answers: Sequence[Any],
    poses: Sequence[Pose],
    body: ArmBody,
    limits: JointLimits,
) -> None:
    for answer, pose in zip(answers, poses, strict=True):
        posture = contender.posture_of(answer)
        tally.success.append(judge(posture, pose, body))
        tally.limits_ok.append(limits.check(posture).ok)
        if contender.iterations_of is not None:
            tally.iterations.append(contender.iterations_of(answer))


# --- report --------------------------------------------------------------------------------------

HEADER = (
    f"{'method':<34}{'median µs':>10}{'p95 µs':>10}{'p99 µs':>10}{'success':>9}"
    f"{'lim.viol':>9}{'med.it':>7}{'speed×ikpy':>11}{'succ×ikpy':>10}"
)


def summary(tally: Tally) -> tuple[float, float, float, float, int, str]:
    times_us = np.array([np.median(t) for t in tally.times_ns]) / 1e3
    p50, p95, p99 = np.percentile(times_us, [50, 95, 99])
    success = float(np.mean(tally.success))
    violations = len(tally.limits_ok) - sum(tally.limits_ok)
    iterations = f"{np.median(tally.iterations):.0f}" if tally.iterations else "—"
    return float(p50), float(p95), float(p99), success, violations, iterations


def print_table(
    title: str, contenders: Sequence[Contender], tallies: Sequence[Tally], reference: int | None
) -> None:
    print(f"\n{title}")
    print(HEADER)
    print("-" * len(HEADER))
    rows = [summary(t) for t in tallies]
    for contender, (p50, p95, p99, success, violations, iterations) in zip(
        contenders, rows, strict=True
    ):
        if reference is None:
            speed = succ = "—"
        else:
            ref_p50, ref_success = rows[reference][0], rows[reference][3]
            speed = f"{ref_p50 / p50:.1f}×"
            succ = f"{success / ref_success:.2f}×" if ref_success > 0 else "—"
        print(
            f"{contender.label:<34}{p50:>10.0f}{p95:>10.0f}{p99:>10.0f}{success:>9.1%}"
            f"{violations:>9d}{iterations:>7}{speed:>11}{succ:>10}"
        )


def machine_line() -> str:
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            for line in handle:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (
        f"machine: {os.cpu_count()} CPUs ({model}), python {platform.python_version()}, "
        f"numpy {np.__version__}, scipy {scipy.__version__}"
    )


def code_line() -> str:
    """The armik commit measured (read-only git queries; ``+local changes`` if armik/ differs)."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = {**os.environ, "GIT_OPTIONAL_LOCKS": "0"}  # never touch the index
    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=root,
            env=env,
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "diff", "--quiet", "HEAD", "--", "armik"], cwd=root, env=env, timeout=10
        ).returncode
    except (OSError, subprocess.SubprocessError):
        return "code: armik (not a git checkout)"
    return f"code: armik @ {head}{' + local changes' if dirty else ''}"


def loop_line() -> str:
    """Whether armik's loop runs compiled (numba) or as plain Python (``ARMIK_JIT=0``)."""
    if LOOP.get() is None:
        return "armik loop: plain Python (ARMIK_JIT=0 or numba missing)"
    import numba

    return f"armik loop: compiled by numba {numba.__version__} (ARMIK_JIT=0 measures plain Python)"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=1000, help="cold targets (default 1000)")
    parser.add_argument("--poses", type=int, help="stream poses (default: as many as --targets)")
    parser.add_argument("--quick", action="store_true", help="100 targets and 100 stream poses")
    parser.add_argument(
        "--cold-repeats", type=int, default=1, help="cold passes; median time per solve (1)"
    )
    parser.add_argument(
        "--stream-repeats", type=int, default=3, help="stream passes; median time per solve (3)"
    )
    parser.add_argument(
        "--scipy-method",
        choices=("dogbox", "trf"),
        default="dogbox",
        help="least_squares method (dogbox; trf, scipy's default, stalls here: see the docstring)",
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    n_targets = 100 if args.quick else args.targets
    n_poses = 100 if args.quick else (args.poses or n_targets)
    if n_targets < 1 or n_poses < 2 or min(args.cold_repeats, args.stream_repeats) < 1:
        parser.error("need --targets ≥ 1, --poses ≥ 2 and repeats ≥ 1")

    config = load_body()
    body, limits = config.body, config.limits
    rng = np.random.default_rng(args.seed)
    cold_poses = [pose_of(p, body) for p in random_inlimit_postures(limits, rng, n_targets)]
    stream_postures, stream_poses = stream_trajectory(body, limits, rng, n_poses)
    linear, angular = peak_speeds(stream_poses)

    cold_params = WangParameters()
    stream_params = replace(cold_params, impose_comfort=False)
    notes: list[str] = []

    def contenders_for(params: WangParameters) -> list[Contender]:
        adaptive = replace(params, adaptive_steps=True)
        chosen = [
            armik_contender("armik optimization", "optimization", params, body, limits),
            armik_contender("armik rules", "rules", params, body, limits),
            armik_contender("armik middle", "middle", params, body, limits),
            armik_contender(
                "armik optimization adaptive_steps", "optimization", adaptive, body, limits
            ),
            dls_contender(body),
            scipy_contender(body, args.scipy_method),
        ]
        try:
            chosen.append(ikpy_contender(body))
        except ImportError:
            if not notes:
                notes.append("ikpy not installed (pip install -e '.[bench]'): its row is skipped")
        return chosen

    cold = contenders_for(cold_params)
    stream = contenders_for(stream_params)
    stream.insert(
        1,
        armik_stream_contender(
            "armik optimization StreamingSolver", "optimization", stream_params, body, limits
        ),
    )
    warm_up(body, limits)  # numba's machine code loaded before timing, as armik teleop does
    reference = len(cold) - 1 if cold[-1].label.startswith("ikpy") else None

    started = dt.datetime.now(dt.UTC)
    print(f"armik IK benchmark — {started:%Y-%m-%d %H:%M} UTC")
    print(machine_line())
    print(code_line())
    print(loop_line())
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    print(f"load average at start: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    if reference is not None:
        import ikpy

        print(f"ikpy {ikpy.__version__}: bounds = DLS_JOINT_BOXES, start nudged 1 mrad inside")
    print(
        f"success = within {POSITION_TOLERANCE_M * 1e3:g} mm and "
        f"{math.degrees(ORIENTATION_TOLERANCE_RAD):g}°; lim.viol = answers outside armik's human "
        f"limits; time per solve: median of {args.cold_repeats} (cold) / {args.stream_repeats} "
        "(stream) interleaved passes"
    )
    for note in notes:
        print(f"note: {note}")

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ikpy warns when a warm start sits on a bound
        tallies = run_cold(
            cold, cold_poses, rest_posture(), args.cold_repeats, body, limits, args.seed + 1
        )
        print_table(f"cold: {n_targets} targets from the rest posture", cold, tallies, reference)
        tallies = run_stream(
            stream, stream_poses, stream_postures[0], args.stream_repeats, body, limits,
            args.seed + 2,
        )  # fmt: skip
    print_table(
        f"stream: {n_poses} poses {STREAM_DT_S * 1e3:g} ms apart (peak {linear:.2f} m/s, "
        f"{angular:.2f} rad/s), warm start from the previous answer",
        stream,
        tallies,
        reference,
    )
    elapsed = dt.datetime.now(dt.UTC) - started
    print(f"\nwall time {elapsed.total_seconds():.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
