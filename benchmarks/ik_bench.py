"""IK speed, success and human-limit table: armik's Wang (1999) solver against generic IK peers.

Two workloads, every contender on the same inputs:

* **cold** — N reachable hand poses (forward kinematics of seeded random postures inside armik's
  human limits), each solved from the rest posture (arm hanging, docs/algorithm.md);
* **stream** — a smooth in-limit joint trajectory mapped by forward kinematics to hand poses 5 ms
  apart (peak hand speed under 1 m/s and 3 rad/s), each solved warm from the contender's previous
  answer, as the teleoperation loop does.

Contenders: armik ``optimization``, ``rules``, ``middle`` and ``optimization`` with
``adaptive_steps=True``; the damped-least-squares baseline (``armik.kinematics.dls``); scipy
``least_squares`` (7 joints, bounds = ``DLS_JOINT_BOXES``, residual = position error in metres and
orientation error as a rotation vector in radians, 2-point finite differences, scipy's default
tolerances); and three generic IK packages on the same 7 joints and body lengths, each chain built
in ``peer_chains.py`` beside this script and checked against armik's forward kinematics
(``tests/test_bench_chains.py``; one probe again at start-up):

* ikpy — a ``Chain``, full pose target, ``orientation_mode="all"``, link bounds =
  ``DLS_JOINT_BOXES``, ikpy's defaults otherwise;
* roboticstoolbox-python — an ``ETS`` with ``qlim`` = ``DLS_JOINT_BOXES``, solved by its C++
  Levenberg–Marquardt ``ik_LM`` with every default (Chan's damping, 30 iterations a search, up to
  100 random restarts inside ``qlim``, E = ½|e|² < 1e-6, answers outside ``qlim`` rejected); the
  first search starts from rest (cold) or from the previous answer (stream);
* Pinocchio (``pin``) — a ``Model`` of 7 revolute joints and the damped-least-squares loop of
  Pinocchio's IK example (``examples/inverse-kinematics.py``: ‖log6‖ < 1e-4, at most 1000 steps,
  damping 1e-12, no joint limits), once with the example's step DT = 0.1 and once with the full
  step DT = 1; its answers are wrapped to [-π, π) before they are judged.

Every answer is judged the same way, outside the timed region: armik's forward kinematics for
success (within 1 mm and 0.5°) and armik's human limits (``JointLimits.check``) for violations and
for "success in the human limits" (a success whose posture is also inside them), whatever bounds
the contender itself knew. Each method's own convergence test differs (printed under each table
for the peers that report one): a peer can call an answer converged that misses 1 mm.

scipy runs ``method="dogbox"`` by default: its default ``trf`` stalls on this redundant (6
residuals, 7 joints) bounded problem, often running to ``max_nfev`` = 700 (measured on 2 cores:
cold median 49 ms, p99 1.1 s; streaming p95 1.1 s even from a warm start 2 mm away), which also
pushes the full run past 8 minutes. ``--scipy-method trf`` measures it anyway.

Timing is ``perf_counter_ns`` around one call from raw inputs (position (3,) + hand matrix (3, 3))
to the contender's answer: for armik that includes building the ``HandTarget`` (its validation),
for ikpy, roboticstoolbox and Pinocchio building the target frame, for scipy building the
residual. The contenders are interleaved target by target (a seeded random order per pose) so
that load from other processes, and warm caches left by the previous contender, fall on all of
them alike; ``--blocked`` runs each contender's whole pass in a row instead (warm caches from one
solve to the next: every short solve gets faster, a C++ one the most). Every pass is repeated
(``--cold-repeats``, default 1; ``--stream-repeats``, default 3) and each solve's time is the
median of its repeats (the answers are deterministic, except roboticstoolbox's random restarts).

The last table is the summary in Markdown (as in docs/benchmarks.md): per method cold and stream
median / p99, success, success in the human limits, and the ratios armik ``solve`` cold median ÷
the row's cold median and armik ``StreamingSolver`` stream median ÷ the row's stream median, from
the same run (≤ 1: armik as fast or faster).

Run: ``python benchmarks/ik_bench.py`` (1000 targets + 1000 stream poses, about 1.5 minutes on
2 cores), ``--quick`` (100 + 100, about 10 s), ``--targets N``, ``--poses N``, ``--seed S``,
``--blocked``. Needs ``pip install -e '.[bench]'`` for the ikpy, roboticstoolbox and Pinocchio
rows (each skipped with a one-line note saying why when its package does not import).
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
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import scipy
from numpy.typing import NDArray
from peer_chains import (  # benchmarks/peer_chains.py, beside this script
    HAND_JOINT_ID,
    ikpy_chain,
    ikpy_pose,
    pinocchio_model,
    pinocchio_pose,
    rtb_ets,
    rtb_pose,
)
from scipy.optimize import least_squares

from armik.config import load_body, load_swivel_prior
from armik.kinematics._fast.loop import LOOP
from armik.kinematics._fast.wang1999 import WangParameters
from armik.kinematics.body import ArmBody
from armik.kinematics.dls import DLS_JOINT_BOXES, solve_dls
from armik.kinematics.frames import angle_between_rotations, rot_x, rot_y, rot_z
from armik.kinematics.frames import rotvec_from_matrix as rotvec
from armik.kinematics.limits import JointLimits
from armik.kinematics.posture import (
    HAND_FROM_CHAIN,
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
from armik.kinematics.solver import HandTarget, StreamingSolver, solve, warm_up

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
    def chain_hand(self) -> FloatArray:
        """The hand frame in the joint chain's column order [dorsal, radial, proximal]."""
        return self.hand @ HAND_FROM_CHAIN.T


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
    claimed_of: Callable[[Any], bool] | None = None  # the method's own success flag
    searches_of: Callable[[Any], int] | None = None  # searches (1 + restarts) it made


@dataclass(slots=True)
class Tally:
    """Per-solve measurements of one contender on one workload."""

    times_ns: list[list[int]]
    success: list[bool]
    limits_ok: list[bool]
    iterations: list[int]
    claimed: list[bool] = field(default_factory=list)
    searches: list[int] = field(default_factory=list)

    @property
    def success_in_limits(self) -> list[bool]:
        """Per target: a success whose posture is also inside armik's human limits."""
        return [s and ok for s, ok in zip(self.success, self.limits_ok, strict=True)]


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
    label: str,
    method: str,
    params: WangParameters,
    body: ArmBody,
    limits: JointLimits,
    trajectory_dependent: bool = False,
) -> Contender:
    """armik's streaming API: one ``StreamingSolver`` per pass, fed raw poses.

    ``trajectory_dependent``: the paper's stream (the loop alone), not anchored.
    """
    current: list[StreamingSolver] = []
    prior = load_swivel_prior() if method == "human" else None

    def start_from(posture: ArmPosture) -> StreamingSolver:
        current[:] = [
            StreamingSolver(
                body,
                limits,
                method=method,
                params=params,
                posture=posture,
                prior=prior,
                trajectory_dependent=trajectory_dependent,
            )
        ]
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
    """Wrist (3,) and chain hand frame (3, 3) of joint vector q: the chain of ``armik.dls``."""
    humerus = rot_x(q[0]) @ rot_y(-q[1]) @ rot_z(q[2])
    elbow = humerus @ rot_x(q[3])
    wrist = -body.upper_arm_m * humerus[:, 2] - body.forearm_m * elbow[:, 2]
    return wrist, elbow @ rot_z(q[4]) @ rot_y(q[5]) @ rot_x(q[6])


def inside_boxes(q: FloatArray, margin: float = 1e-3) -> FloatArray:
    """q moved at least ``margin`` inside the joint boxes (a start on a bound stalls trf)."""
    return np.clip(q, LOW + margin, HIGH - margin)


def scipy_contender(body: ArmBody, method: str) -> Contender:
    def run(pose: Pose, start: FloatArray) -> Any:
        target_position, target_chain = pose.position_m, pose.chain_hand

        def residual(q: FloatArray) -> FloatArray:
            wrist, chain_hand = chain_pose(q, body)
            return np.concatenate([wrist - target_position, rotvec(chain_hand @ target_chain.T)])

        return least_squares(residual, inside_boxes(start), bounds=(LOW, HIGH), method=method).x

    return Contender(
        f"scipy least_squares ({method})",
        run,
        start_from=joints_of,
        next_start=lambda q: q,
        posture_of=posture_of_joints,
    )


def check_chain(label: str, chain_pose_of: Callable[[FloatArray], Any], body: ArmBody) -> None:
    """Start-up self-check: the peer chain's forward kinematics is armik's on one probe.

    ``tests/test_bench_chains.py`` does the thorough check (random joint vectors, 1e-9).
    """
    q = np.array([0.3, 0.4, -0.2, 0.9, 0.5, -0.3, 0.1])
    wrist, chain_hand = chain_pose_of(q)
    expected = pose_of(posture_of_joints(q), body)
    if not (
        np.allclose(wrist, expected.position_m, rtol=0.0, atol=1e-12)
        and np.allclose(chain_hand, expected.chain_hand, rtol=0.0, atol=1e-12)
    ):
        raise RuntimeError(f"the {label} chain does not match armik's forward kinematics")


def frame_4x4(pose: Pose) -> FloatArray:
    """The homogeneous target frame (wrist centre, joint-chain hand frame) the peers take."""
    frame = np.eye(4)
    frame[:3, :3] = pose.chain_hand
    frame[:3, 3] = pose.position_m
    return frame


def ikpy_contender(body: ArmBody) -> Contender:
    chain = ikpy_chain(body)
    check_chain("ikpy", lambda q: ikpy_pose(chain, q), body)

    def run(pose: Pose, start: FloatArray) -> Any:
        return chain.inverse_kinematics(
            pose.position_m, pose.chain_hand, orientation_mode="all", initial_position=start
        )

    return Contender(
        "ikpy (Chain, orientation all)",
        run,
        start_from=lambda posture: np.array([0.0, *joints_of(posture), 0.0]),
        next_start=lambda full: full,
        posture_of=lambda full: posture_of_joints(np.asarray(full)[1:8]),
    )


def rtb_contender(body: ArmBody) -> Contender:
    """roboticstoolbox's C++ Levenberg–Marquardt, ``ETS.ik_LM``, all its defaults.

    Defaults: Chan's damping (k = 1), 30 iterations a search, up to 100 restarts from random joint
    vectors inside ``qlim`` (``slimit``), converged when E = ½ eᵀe < 1e-6 (e = position error, m,
    and angle-axis error, rad), an answer outside ``qlim`` rejected (``joint_limits=True``). The
    first search starts from the given start: rest cold, the previous answer on the stream.
    """
    ets = rtb_ets(body)
    check_chain("roboticstoolbox", lambda q: rtb_pose(ets, q), body)
    return Contender(
        "roboticstoolbox ik_LM (C++)",
        lambda pose, start: ets.ik_LM(frame_4x4(pose), q0=start),
        start_from=joints_of,
        next_start=lambda solution: solution.q,
        posture_of=lambda solution: posture_of_joints(solution.q),
        iterations_of=lambda solution: solution.iterations,
        claimed_of=lambda solution: bool(solution.success),
        searches_of=lambda solution: int(solution.searches),
    )


@dataclass(frozen=True, slots=True)
class PinocchioAnswer:
    q: FloatArray
    success: bool
    iterations: int


# The constants of Pinocchio's IK example (examples/inverse-kinematics.py, the one its docs show):
# stop when ‖log6‖ < eps, at most IT_MAX steps, damping 1e-12; its step DT is 0.1.
PINOCCHIO_EPS = 1e-4
PINOCCHIO_IT_MAX = 1000
PINOCCHIO_DAMP = 1e-12


def wrap_angles(q: FloatArray) -> FloatArray:
    """Joint angles wrapped to [-π, π): the unbounded loop may return whole turns too many."""
    return (np.asarray(q, dtype=float) + math.pi) % (2.0 * math.pi) - math.pi


def pinocchio_contender(body: ArmBody, dt: float, label: str) -> Contender:
    """Pinocchio's damped-least-squares IK example loop on armik's arm, step ``dt``.

    The loop of the docs verbatim (local-frame log6 error, ``Jlog6``-corrected joint Jacobian,
    ``v = -Jᵀ (J Jᵀ + damp I)⁻¹ err``, ``integrate(q, v·DT)``); like the example it knows no joint
    limits. Its answers are wrapped to [-π, π) before they are judged (outside the timed call).
    """
    import pinocchio as pin

    model = pinocchio_model(body)
    data = model.createData()
    check_chain("Pinocchio", lambda q: pinocchio_pose(model, data, q), body)
    damping = PINOCCHIO_DAMP * np.eye(6)
    forward, log6, jlog6 = pin.forwardKinematics, pin.log, pin.Jlog6
    jacobian, integrate, oMi = pin.computeJointJacobian, pin.integrate, data.oMi  # noqa: N806 (the docs' names)
    hand, norm, solve_linear = HAND_JOINT_ID, np.linalg.norm, np.linalg.solve

    def run(pose: Pose, start: FloatArray) -> PinocchioAnswer:
        oMdes = pin.SE3(pose.chain_hand, pose.position_m)  # noqa: N806 (the docs' names)
        q = start
        i = 0
        while True:
            forward(model, data, q)
            iMd = oMi[hand].actInv(oMdes)  # noqa: N806 (the docs' names)
            err = log6(iMd).vector  # in the joint frame
            if norm(err) < PINOCCHIO_EPS:
                return PinocchioAnswer(q, True, i)
            if i >= PINOCCHIO_IT_MAX:
                return PinocchioAnswer(q, False, i)
            J = jacobian(model, data, q, hand)  # noqa: N806 (the docs' names); in the joint frame
            J = -np.dot(jlog6(iMd.inverse()), J)  # noqa: N806 (the docs' names)
            v = -J.T.dot(solve_linear(J.dot(J.T) + damping, err))
            q = integrate(model, q, v * dt)
            i += 1

    return Contender(
        label,
        run,
        start_from=joints_of,
        next_start=lambda answer: answer.q,
        posture_of=lambda answer: posture_of_joints(wrap_angles(answer.q)),
        iterations_of=lambda answer: answer.iterations,
        claimed_of=lambda answer: answer.success,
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
    blocked: bool = False,
) -> list[Tally]:
    """Every pose from ``start``, contenders interleaved per pose (``interleaving`` order).

    ``blocked``: each contender solves all the poses in a row instead (contenders in a seeded
    random order per pass), so its caches stay warm from one solve to the next.
    """
    tallies = [Tally([[] for _ in poses], [], [], []) for _ in contenders]
    starts = [c.start_from(start) for c in contenders]
    answers: list[list[Any]] = [[None] * len(poses) for _ in contenders]
    order = interleaving(len(contenders), seed)

    def one(i: int, j: int) -> None:
        t0 = time.perf_counter_ns()
        answer = contenders[j].solve(poses[i], starts[j])
        tallies[j].times_ns[i].append(time.perf_counter_ns() - t0)
        answers[j][i] = answer

    for _ in range(repeats):
        one_pass(len(poses), order, blocked, one)
    for contender, tally, found in zip(contenders, tallies, answers, strict=True):
        record(contender, tally, found, poses, body, limits)
    return tallies


def one_pass(
    n_poses: int, order: Iterator[list[int]], blocked: bool, one: Callable[[int, int], None]
) -> None:
    """Every pose by every contender once: per pose in a fresh random order, or with
    ``blocked`` each contender's whole pass in a row."""
    if blocked:
        for j in next(order):
            for i in range(n_poses):
                one(i, j)
    else:
        for i in range(n_poses):
            for j in next(order):
                one(i, j)


def run_stream(
    contenders: Sequence[Contender],
    poses: Sequence[Pose],
    first: ArmPosture,
    repeats: int,
    body: ArmBody,
    limits: JointLimits,
    seed: int,
    blocked: bool = False,
) -> list[Tally]:
    """The poses in order, each contender warm-started from its own previous answer.

    Interleaved per pose, or with ``blocked`` each contender's whole pass in a row (``run_cold``).
    """
    tallies = [Tally([[] for _ in poses], [], [], []) for _ in contenders]
    answers: list[list[Any]] = [[None] * len(poses) for _ in contenders]
    order = interleaving(len(contenders), seed)
    starts: list[Any] = []

    def one(i: int, j: int) -> None:
        t0 = time.perf_counter_ns()
        answer = contenders[j].solve(poses[i], starts[j])
        tallies[j].times_ns[i].append(time.perf_counter_ns() - t0)
        answers[j][i] = answer
        starts[j] = contenders[j].next_start(answer)

    for _ in range(repeats):
        starts[:] = [c.start_from(first) for c in contenders]
        one_pass(len(poses), order, blocked, one)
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
        if contender.claimed_of is not None:
            tally.claimed.append(contender.claimed_of(answer))
        if contender.searches_of is not None:
            tally.searches.append(contender.searches_of(answer))


# --- report --------------------------------------------------------------------------------------

HEADER = (
    f"{'method':<38}{'median µs':>10}{'p95 µs':>10}{'p99 µs':>10}{'success':>9}"
    f"{'in.lim':>8}{'lim.viol':>9}{'med.it':>7}{'speed×ikpy':>11}{'succ×ikpy':>10}"
)

COLD_REFERENCE = "armik optimization"  # armik's cold ``solve``
STREAM_REFERENCE = "armik optimization StreamingSolver"


@dataclass(frozen=True, slots=True)
class Row:
    """One contender's figures on one workload."""

    p50: float
    p95: float
    p99: float
    success: float
    success_in_limits: float
    violations: int
    iterations: str


def summary(tally: Tally) -> Row:
    times_us = np.array([np.median(t) for t in tally.times_ns]) / 1e3
    p50, p95, p99 = np.percentile(times_us, [50, 95, 99])
    iterations = f"{np.median(tally.iterations):.0f}" if tally.iterations else "—"
    return Row(
        float(p50),
        float(p95),
        float(p99),
        float(np.mean(tally.success)),
        float(np.mean(tally.success_in_limits)),
        len(tally.limits_ok) - sum(tally.limits_ok),
        iterations,
    )


def print_table(
    title: str, contenders: Sequence[Contender], tallies: Sequence[Tally], reference: int | None
) -> dict[str, Row]:
    print(f"\n{title}")
    print(HEADER)
    print("-" * len(HEADER))
    rows = [summary(t) for t in tallies]
    for contender, row in zip(contenders, rows, strict=True):
        if reference is None:
            speed = succ = "—"
        else:
            ref = rows[reference]
            speed = f"{ref.p50 / row.p50:.1f}×"
            succ = f"{row.success / ref.success:.2f}×" if ref.success > 0 else "—"
        print(
            f"{contender.label:<38}{row.p50:>10.0f}{row.p95:>10.0f}{row.p99:>10.0f}"
            f"{row.success:>9.1%}{row.success_in_limits:>8.1%}{row.violations:>9d}"
            f"{row.iterations:>7}{speed:>11}{succ:>10}"
        )
    for contender, tally in zip(contenders, tallies, strict=True):
        if tally.claimed:
            claimed = np.array(tally.claimed)
            judged = np.array(tally.success)
            line = (
                f"  {contender.label}: own success flag on {claimed.mean():.1%}, judged success "
                f"on {judged.mean():.1%}, flag without judged success {np.sum(claimed & ~judged)}"
            )
            if tally.searches:
                searches = np.array(tally.searches)
                line += (
                    f"; searches per solve median {np.median(searches):.0f}, p99 "
                    f"{np.percentile(searches, 99):.0f}, max {searches.max()}, "
                    f"> 1 on {np.mean(searches > 1):.1%}"
                )
            print(line)
    return {c.label: row for c, row in zip(contenders, rows, strict=True)}


def ratio(reference: Row | None, row: Row | None) -> str:
    """armik's median ÷ this row's median (≤ 1: armik at least as fast)."""
    if reference is None or row is None:
        return "—"
    return f"{reference.p50 / row.p50:.2f}"


def markdown_table(cold: dict[str, Row], stream: dict[str, Row]) -> list[str]:
    """One row per method: both workloads, success in the human limits, ratios against armik."""
    labels = list(cold) + [label for label in stream if label not in cold]
    cold_ref, stream_ref = cold.get(COLD_REFERENCE), stream.get(STREAM_REFERENCE)
    lines = [
        "| method | cold median / p99 (µs) | cold success | cold success in human limits "
        "| stream median / p99 (µs) | stream success | stream success in human limits "
        "| armik `solve` cold ÷ this | armik `StreamingSolver` ÷ this |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for label in labels:
        c, s = cold.get(label), stream.get(label)
        cells = [label]
        for row in (c, s):
            if row is None:
                cells += ["—", "—", "—"]
            else:
                cells += [
                    f"{row.p50:.0f} / {row.p99:.0f}",
                    f"{row.success:.1%}",
                    f"{row.success_in_limits:.1%}",
                ]
        cells += [ratio(cold_ref, c), ratio(stream_ref, s)]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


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
    parser.add_argument(
        "--blocked",
        action="store_true",
        help="each method solves a whole pass in a row instead of interleaved target by target",
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    n_targets = 100 if args.quick else args.targets
    n_poses = 100 if args.quick else (args.poses or n_targets)
    if n_targets < 1 or n_poses < 2 or min(args.cold_repeats, args.stream_repeats) < 1:
        parser.error("need --targets ≥ 1, --poses ≥ 2 and repeats ≥ 1")
    command = " ".join(["python benchmarks/ik_bench.py", *(sys.argv[1:] if argv is None else argv)])

    config = load_body()
    body, limits = config.body, config.limits
    rng = np.random.default_rng(args.seed)
    cold_poses = [pose_of(p, body) for p in random_inlimit_postures(limits, rng, n_targets)]
    stream_postures, stream_poses = stream_trajectory(body, limits, rng, n_poses)
    linear, angular = peak_speeds(stream_poses)

    cold_params = WangParameters()
    stream_params = replace(cold_params, impose_comfort=False)
    notes: dict[str, str] = {}  # peer → why its rows are skipped
    versions: dict[str, str] = {}

    def peer(name: str, make: Callable[[], Contender]) -> list[Contender]:
        """The peer's contender, or none with a note when its package does not import."""
        try:
            return [make()]
        except ImportError as error:
            notes[name] = f"{name} skipped: {error} (pip install -e '.[bench]' installs the peers)"
            return []

    def contenders_for(params: WangParameters) -> list[Contender]:
        adaptive = replace(params, adaptive_steps=True)
        return [
            armik_contender(COLD_REFERENCE, "optimization", params, body, limits),
            armik_contender("armik rules", "rules", params, body, limits),
            armik_contender("armik middle", "middle", params, body, limits),
            armik_contender(
                "armik optimization adaptive_steps", "optimization", adaptive, body, limits
            ),
            dls_contender(body),
            scipy_contender(body, args.scipy_method),
            *peer("ikpy", lambda: ikpy_contender(body)),
            *peer("roboticstoolbox-python", lambda: rtb_contender(body)),
            *peer(
                "Pinocchio (pin)",
                lambda: pinocchio_contender(body, 0.1, "Pinocchio DLS (docs loop, DT 0.1)"),
            ),
            *peer(
                "Pinocchio (pin)",
                lambda: pinocchio_contender(body, 1.0, "Pinocchio DLS (same loop, DT 1)"),
            ),
        ]

    cold = contenders_for(cold_params)
    stream = contenders_for(stream_params)
    stream.insert(
        1,
        armik_stream_contender(STREAM_REFERENCE, "optimization", stream_params, body, limits),
    )
    stream.insert(
        2,
        armik_stream_contender(
            "armik optimization StreamingSolver, trajectory_dependent", "optimization",
            stream_params, body, limits, trajectory_dependent=True,
        ),
    )  # fmt: skip
    stream.insert(
        3,
        armik_stream_contender("armik human StreamingSolver", "human", stream_params, body, limits),
    )
    for name, module in (
        ("ikpy", "ikpy"),
        ("roboticstoolbox-python", "roboticstoolbox"),
        ("pin", "pinocchio"),
    ):
        if module in sys.modules:
            versions[name] = str(getattr(sys.modules[module], "__version__", "?"))
    warm_up(body, limits)  # numba's machine code loaded before timing, as armik teleop does
    labels = [c.label for c in cold]
    reference = next((i for i, label in enumerate(labels) if label.startswith("ikpy")), None)

    started = dt.datetime.now(dt.UTC)
    print(f"armik IK benchmark — {started:%Y-%m-%d %H:%M} UTC")
    print(f"command: {command}")
    print(machine_line())
    print(code_line())
    print(loop_line())
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    print(f"load average at start: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    if "ikpy" in versions:
        print(f"ikpy {versions['ikpy']}: bounds = DLS_JOINT_BOXES, start nudged 1 mrad inside")
    if "roboticstoolbox-python" in versions:
        print(
            f"roboticstoolbox-python {versions['roboticstoolbox-python']}: ETS.ik_LM defaults "
            "(Chan, 30 iterations × up to 100 searches, E = ½|e|² < 1e-6, answers outside "
            "qlim = DLS_JOINT_BOXES rejected); first search from the start"
        )
    if "pin" in versions:
        print(
            f"pin (Pinocchio) {versions['pin']}: the docs' IK loop (|log6| < 1e-4, at most 1000 "
            "steps, damp 1e-12, no joint limits), step DT 0.1 as in the docs and DT 1"
        )
    print(
        f"success = within {POSITION_TOLERANCE_M * 1e3:g} mm and "
        f"{math.degrees(ORIENTATION_TOLERANCE_RAD):g}°; in.lim = success inside armik's human "
        "limits (JointLimits.check); lim.viol = answers outside them; time per solve: median of "
        f"{args.cold_repeats} (cold) / {args.stream_repeats} (stream) passes, "
        + ("each method's pass in a row (--blocked)" if args.blocked else "interleaved per target")
    )
    for note in notes.values():
        print(f"note: {note}")

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ikpy warns when a warm start sits on a bound
        tallies = run_cold(
            cold,
            cold_poses,
            rest_posture(),
            args.cold_repeats,
            body,
            limits,
            args.seed + 1,
            args.blocked,
        )
        cold_rows = print_table(
            f"cold: {n_targets} targets from the rest posture", cold, tallies, reference
        )
        tallies = run_stream(
            stream, stream_poses, stream_postures[0], args.stream_repeats, body, limits,
            args.seed + 2, args.blocked,
        )  # fmt: skip
    stream_reference = None if reference is None else reference + 1  # StreamingSolver inserted
    stream_rows = print_table(
        f"stream: {n_poses} poses {STREAM_DT_S * 1e3:g} ms apart (peak {linear:.2f} m/s, "
        f"{angular:.2f} rad/s), warm start from the previous answer",
        stream,
        tallies,
        stream_reference,
    )
    print(
        f"\nsummary (`{command}`; ratios = armik's median ÷ the row's median in this run, "
        "≤ 1: armik as fast or faster):"
    )
    for line in markdown_table(cold_rows, stream_rows):
        print(line)
    elapsed = dt.datetime.now(dt.UTC) - started
    print(f"\nwall time {elapsed.total_seconds():.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
