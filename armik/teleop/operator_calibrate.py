"""``armik operator-calibrate``: the device-to-body mapping measured from reference postures.

The operator holds two or three postures with the arm straight, each for about two seconds, while
the pose source streams. In the operator's own body frame (docs/algorithm.md: origin at the
shoulder, X lateral, Y forward, Z up) each posture puts the wrist at a known direction from the
shoulder and the hand in a known frame:

* ``hanging``: the arm hanging at the side, thumb forward (the zero posture: u = −Z, v = +Y);
* ``forward``: the arm straight forward at shoulder height, thumb up (u = +Y, v = +Z);
* ``side``: the arm straight out to the side at shoulder height, thumb up (u = +X, v = +Z).

The device reports each as a wrist position ``w_k`` and a hand frame ``R_k``. The model is
``w_k = s + L · Rᵀ d_k`` and ``R_k = Rᵀ H_k``, with the unknowns ``R`` (body ← device), the
shoulder ``s`` (device frame) and the operator's straight-arm length ``L``: ``R`` is the best
rotation (Kabsch, by SVD) taking the measured directions between the postures' wrists and the
measured hand axes onto the known ones; ``L`` the least-squares stretch of the wrist-to-wrist
vectors; ``s`` the mean of ``w_k − L Rᵀ d_k``. The rig's ``[operator]`` table then maps the
operator's shoulder to the rig's and scales the operator's arm to the rig's::

    scale = arm_m / L,   offset_m = −scale · R s,   rotation_matrix = R

(``armik.teleop.operator_map``). For a left arm the known directions and frames are the mirror
images of these (body axes, X to the person's right: ``side`` is then −X), which is what the left
arm's solver takes (it mirrors them itself). With ``mirror = true`` in the table (the operator's
other hand drives this arm), the samples are mirrored first, as the mapping does. The table is
rewritten with tomlkit, so every comment of the rig file stays.
"""

from __future__ import annotations

import argparse
import difflib
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from armik.config import TEXT_ENCODING, check_writable
from armik.errors import CalibrationError, ConfigError, InputError
from armik.kinematics.frames import mirror_hand_frame, mirror_point

__all__ = [
    "POSTURES",
    "OperatorCalibration",
    "PostureSample",
    "ReferencePosture",
    "add_operator_calibrate_command",
    "hold_posture",
    "solve_calibration",
    "write_operator_table",
]

FloatArray = NDArray[np.float64]

#: A hold whose wrist wandered farther than this from its mean is measured again, not used.
MAX_SPREAD_M = 0.03
#: Fewer poses than this in a hold cannot be averaged into a posture.
MIN_POSES_PER_HOLD = 5


@dataclass(frozen=True, slots=True, eq=False)
class ReferencePosture:
    """A posture the operator holds: where the straight arm points, how the hand is turned.

    Attributes:
        name: ``hanging``, ``forward`` or ``side``.
        prompt: What the operator is told to do.
        direction: Shoulder → wrist, a unit vector in the operator's body frame.
        R_body_hand: The hand frame held (columns u, v, w).
    """

    name: str
    prompt: str
    direction: FloatArray
    R_body_hand: FloatArray


def _posture(name: str, prompt: str, direction: Sequence[float], u: Sequence[float],
             v: Sequence[float]) -> ReferencePosture:  # fmt: skip
    u_, v_ = np.array(u, dtype=float), np.array(v, dtype=float)
    frame = np.column_stack([u_, v_, np.cross(u_, v_)])
    return ReferencePosture(name, prompt, np.array(direction, dtype=float), frame)


POSTURES = {
    p.name: p
    for p in (
        _posture("hanging", "let the arm hang straight at your side, thumb forward",
                 [0, 0, -1], [0, 0, -1], [0, 1, 0]),
        _posture("forward", "hold the arm straight forward at shoulder height, thumb up",
                 [0, 1, 0], [0, 1, 0], [0, 0, 1]),
        _posture("side", "hold the arm straight out to the side at shoulder height, thumb up",
                 [1, 0, 0], [1, 0, 0], [0, 0, 1]),
    )
}  # fmt: skip


@dataclass(frozen=True, slots=True, eq=False)
class PostureSample:
    """One held posture as the device saw it (averaged over the hold).

    Attributes:
        posture: Which posture.
        position_m: Mean wrist position, device frame.
        R_device_hand: Mean hand frame, device frame.
        spread_m: Largest distance of a sample from the mean position.
        count: Poses averaged.
    """

    posture: ReferencePosture
    position_m: FloatArray
    R_device_hand: FloatArray
    spread_m: float
    count: int


@dataclass(frozen=True, slots=True, eq=False)
class OperatorCalibration:
    """The measured mapping and how well the postures fit it.

    Attributes:
        R_body_device: Body ← device rotation (the table's ``rotation_matrix``).
        shoulder_m: The operator's shoulder in the device frame (mirrored if ``mirror``).
        operator_arm_m: The operator's straight arm, shoulder to wrist, device metres.
        scale: Rig arm / operator arm (the table's ``scale``).
        offset_m: The table's ``offset_m``.
        mirror: The table's ``mirror`` (kept as it was).
        position_residual_m: Largest wrist misfit of the model over the postures.
        orientation_residual_rad: Largest hand-frame misfit.
    """

    R_body_device: FloatArray
    shoulder_m: FloatArray
    operator_arm_m: float
    scale: float
    offset_m: FloatArray
    mirror: bool
    position_residual_m: float
    orientation_residual_rad: float


# --- measuring ---------------------------------------------------------------------------------


def hold_posture(
    source: Any,
    posture: ReferencePosture,
    *,
    settle_s: float,
    hold_s: float,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
    say: Callable[[str], None] = lambda text: None,
    poll_s: float = 0.01,
) -> PostureSample:
    """Prompt for a posture, give the operator ``settle_s`` to get there, average ``hold_s``.

    Every pose counts, whatever its ``enabled`` flag: the operator need not hold the dead-man
    switch while calibrating.

    Raises:
        CalibrationError: Too few poses came during the hold, or the wrist moved too much.
    """
    say(f"{posture.name}: {posture.prompt}; hold it when the countdown ends")
    start = clock()
    announced = None
    while clock() - start < settle_s:
        left = math.ceil(settle_s - (clock() - start))
        if left != announced:
            announced = left
            say(f"  {left}…")
        source.poll()  # keep the stream drained: the hold must average fresh poses only
        sleep(poll_s)
    say(f"  hold still ({hold_s:g} s)")
    positions: list[FloatArray] = []
    frames: list[FloatArray] = []
    end = clock() + hold_s
    while clock() < end:
        pose = source.poll()
        if pose is not None:
            positions.append(pose.position_m)
            frames.append(pose.R_body_hand)
        sleep(poll_s)
    if len(positions) < MIN_POSES_PER_HOLD:
        raise CalibrationError(
            f"{posture.name}: {len(positions)} poses during the {hold_s:g} s hold "
            f"(need {MIN_POSES_PER_HOLD}): is the device streaming?"
        )
    points = np.array(positions)
    mean = points.mean(axis=0)
    spread = float(np.linalg.norm(points - mean, axis=1).max())
    if spread > MAX_SPREAD_M:
        raise CalibrationError(
            f"{posture.name}: the wrist moved {spread * 100:.1f} cm during the hold (at most "
            f"{MAX_SPREAD_M * 100:.0f} cm): hold still and run it again"
        )
    R_mean = Rotation.from_matrix(np.array(frames)).mean().as_matrix()
    say("  got it")
    return PostureSample(posture, mean, R_mean, spread, len(positions))


# --- solving -----------------------------------------------------------------------------------


def _kabsch(device: FloatArray, body: FloatArray) -> FloatArray:
    """The rotation R minimising Σ |R a_i − b_i|² (rows a_i of ``device``, b_i of ``body``)."""
    U, _, Vt = np.linalg.svd(body.T @ device)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    R: FloatArray = U @ D @ Vt
    return R


#: Misfits beyond which a calibration is refused, not written: a person holding the prompted
#: postures by eye is within about 15° and 3 cm; a swapped quaternion order reads 180°.
MAX_HAND_MISFIT_RAD = math.radians(40.0)
MAX_WRIST_MISFIT_M = 0.10


def solve_calibration(
    samples: Sequence[PostureSample], arm_m: float, mirror: bool = False, side: str = "right"
) -> OperatorCalibration:
    """The ``[operator]`` mapping that best explains the held postures (module docstring).

    Args:
        samples: Two or three different postures.
        arm_m: The rig's straight arm, shoulder to wrist (upper arm + forearm), metres.
        mirror: The table's ``mirror``: the samples are mirrored first, as the mapping will.
        side: The arm calibrated: a left arm's known postures are the mirror images.

    Raises:
        CalibrationError: Fewer than two postures, one twice, wrists too close together to
            measure the operator's arm, or a misfit beyond ``MAX_HAND_MISFIT_RAD`` /
            ``MAX_WRIST_MISFIT_M`` (a posture not held, a quaternion order swapped).
    """
    names = [s.posture.name for s in samples]
    if len(samples) < 2 or len(set(names)) != len(names):
        raise CalibrationError(f"need two or three different postures, got {', '.join(names)}")
    wrists = np.array([mirror_point(s.position_m) if mirror else s.position_m for s in samples])
    frames = [mirror_hand_frame(s.R_device_hand) if mirror else s.R_device_hand for s in samples]
    left = side == "left"
    directions = np.array(
        [mirror_point(s.posture.direction) if left else s.posture.direction for s in samples]
    )
    known_frames = [
        mirror_hand_frame(s.posture.R_body_hand) if left else s.posture.R_body_hand for s in samples
    ]
    device_vectors, body_vectors = [], []
    pairs = [(i, j) for i in range(len(samples)) for j in range(i + 1, len(samples))]
    for i, j in pairs:
        measured = wrists[j] - wrists[i]
        if np.linalg.norm(measured) < 0.05:
            raise CalibrationError(
                f"the wrist was in the same place for {names[i]} and {names[j]}: "
                "were the postures held as prompted?"
            )
        device_vectors.append(measured / np.linalg.norm(measured))
        known = directions[j] - directions[i]
        body_vectors.append(known / np.linalg.norm(known))
    for frame, known_frame in zip(frames, known_frames, strict=True):
        for axis in (0, 1):  # u and v; w follows
            device_vectors.append(frame[:, axis])
            body_vectors.append(known_frame[:, axis])
    R = _kabsch(np.array(device_vectors), np.array(body_vectors))
    stretch = sum(float((wrists[j] - wrists[i]) @ (R.T @ (directions[j] - directions[i])))
                  for i, j in pairs)  # fmt: skip
    length = stretch / sum(float(np.sum((directions[j] - directions[i]) ** 2)) for i, j in pairs)
    if not length > 0.05:
        raise CalibrationError(f"the operator's arm measures {length:.3f} m: check the postures")
    shoulders = wrists - length * (R.T @ directions.T).T
    shoulder = shoulders.mean(axis=0)
    position_residual = float(np.linalg.norm(shoulders - shoulder, axis=1).max())
    orientation_residual = max(
        float(Rotation.from_matrix(known.T @ R @ frame).magnitude())
        for known, frame in zip(known_frames, frames, strict=True)
    )
    if orientation_residual > MAX_HAND_MISFIT_RAD or position_residual > MAX_WRIST_MISFIT_M:
        hands_deg = math.degrees(orientation_residual)
        raise CalibrationError(
            f"no one mapping explains the postures: hands {hands_deg:.0f}° "
            f"and wrists {position_residual * 100:.0f} cm apart from it (at most "
            f"{math.degrees(MAX_HAND_MISFIT_RAD):.0f}° and {MAX_WRIST_MISFIT_M * 100:.0f} cm): was "
            "each posture held as prompted, and is the quaternion order the one its key names?"
        )
    scale = arm_m / length
    return OperatorCalibration(
        R_body_device=R,
        shoulder_m=shoulder,
        operator_arm_m=length,
        scale=scale,
        offset_m=-scale * (R @ shoulder),
        mirror=mirror,
        position_residual_m=position_residual,
        orientation_residual_rad=orientation_residual,
    )


# --- the rig file ------------------------------------------------------------------------------


def write_operator_table(
    text: str, calibration: OperatorCalibration, arm: str | None = None
) -> str:
    """The rig file with ``[operator]``'s rotation, offset and scale replaced; comments kept.

    With ``arm``, the table is that arm's ``[arm.<arm>.operator]`` of a two-arm rig. Other keys
    of the table (``mirror``, ``engage``) and every other table stay as they were; a file
    without the table gets one (``[operator]`` at its end).

    Raises:
        ConfigError: The file is not valid TOML.
    """
    import tomlkit
    from tomlkit.exceptions import TOMLKitError

    try:
        document = tomlkit.parse(text)
    except TOMLKitError as err:
        raise ConfigError(f"cannot edit the rig file: {err}") from err
    parent: Any = document if arm is None else document["arm"][arm]
    if "operator" not in parent:
        if arm is None:
            parent.add(tomlkit.nl())
        parent.add("operator", tomlkit.table())
    table: Any = parent["operator"]
    rows = tomlkit.array().multiline(True)
    for row in calibration.R_body_device:
        rows.append([_rounded(x, 6) for x in row])
    table["rotation_matrix"] = rows
    table["offset_m"] = [_rounded(x, 4) for x in calibration.offset_m]
    table["scale"] = _rounded(calibration.scale, 4)
    return tomlkit.dumps(document)


def _rounded(value: float, digits: int) -> float:
    return float(round(float(value), digits)) + 0.0  # + 0.0: no "-0.0" in the file


# --- the command -------------------------------------------------------------------------------

EXAMPLE = """examples:
  armik operator-calibrate --source webxr --rig my_rig.toml     # open the page, then follow the prompts
  armik operator-calibrate --source udp://127.0.0.1:9870 --rig my_rig.toml --postures hanging,forward
"""  # noqa: E501


def add_operator_calibrate_command(commands: argparse._SubParsersAction[Any]) -> None:
    """Register ``armik operator-calibrate``."""
    from armik.teleop.command import add_tls_options

    parser = commands.add_parser(
        "operator-calibrate",
        help="measure the device-to-body mapping from held postures; write the rig's [operator]",
        description="Prompts (on stderr) for two or three postures, each held still for about "
        "two seconds with the arm straight; computes the device-to-body rotation, the shoulder "
        "position and the arm-length scale, and writes them to the rig file's [operator] table, "
        "keeping its comments.",
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--rig", required=True, metavar="FILE", help="rig file (TOML) to update")
    parser.add_argument("--source", required=True, help="as for armik teleop")
    add_tls_options(parser)
    parser.add_argument(
        "--postures",
        default="hanging,forward,side",
        help="which, in order (default %(default)s; two are enough)",
    )
    parser.add_argument("--hold", type=float, default=2.0, metavar="S", help="hold each (s)")
    parser.add_argument(
        "--settle", type=float, default=3.0, metavar="S", help="time to get into each (s)"
    )
    parser.add_argument(
        "--arm",
        choices=("left", "right"),
        help="a two-arm rig: the arm whose [arm.X.operator] this measures (its hand's poses)",
    )
    parser.add_argument("--out", metavar="FILE", help="write here instead of the rig file")
    parser.add_argument("--dry-run", action="store_true", help="print the change, write nothing")
    parser.set_defaults(run=_run)


@dataclass
class PosesOfArm:
    """A pose source seen through one arm: poses another arm's ``"arm"`` names are skipped.

    One stream may carry both hands; a held posture must average one hand only. A pose without
    ``"arm"`` counts for any arm (a source that streams one hand).
    """

    source: Any
    arm: str

    def poll(self) -> Any:
        """The next pose of this arm, or None (at most a few others are skipped per call)."""
        for _ in range(8):
            pose = self.source.poll()
            if pose is None or pose.arm in (None, self.arm):
                return pose
        return None


def _run(args: argparse.Namespace) -> int:
    from armik.teleop.command import open_source
    from armik.teleop.session import load_setup

    names = [name.strip() for name in args.postures.split(",") if name.strip()]
    unknown = [name for name in names if name not in POSTURES]
    if unknown:
        raise InputError(f"--postures: unknown {unknown[0]!r} (choose from {', '.join(POSTURES)})")
    if len(names) < 2 or len(set(names)) != len(names):  # before the operator holds the first
        raise InputError(f"--postures: give two or three different postures, got {args.postures!r}")
    if not (args.hold > 0 and args.settle >= 0):
        raise InputError("--hold must be positive and --settle not negative")
    setup = load_setup(args.rig)  # refuses a bad rig file before the operator stands up
    operator_map = setup.operator_map
    if setup.arms:
        arms = {a.arm: a for a in setup.arms}
        if args.arm not in arms:
            which = " or --arm ".join(arms)
            raise InputError(f"--arm: {args.rig} has two arms: give --arm {which}")
        operator_map = arms[args.arm].operator_map
    elif args.arm is not None:
        raise InputError(f"--arm {args.arm}: {args.rig} has one arm; leave --arm out")
    rig_path = Path(args.rig)
    text = rig_path.read_text(encoding=TEXT_ENCODING)
    out = Path(args.out) if args.out else rig_path
    if not args.dry_run:  # before the postures are held, not after
        check_writable(str(out), "--out")
    # A webcam reads the operator's arm of that side: --arm's, else the one-arm rig's own.
    source = open_source(args, arm=args.arm or setup.teleop.side)
    poses = source if args.arm is None else PosesOfArm(source, args.arm)
    samples = []
    try:  # postures not held, or no one mapping fits them: the operator's input, exit 2
        try:
            for name in names:
                samples.append(_hold_with_retries(poses, POSTURES[name], args.settle, args.hold))
        finally:
            source.close()
        arm_m = setup.body.body.reach_m
        side = args.arm if setup.arms else setup.teleop.side
        calibration = solve_calibration(samples, arm_m, operator_map.mirror, side)
    except CalibrationError as err:
        raise InputError(str(err)) from err
    new = write_operator_table(text, calibration, args.arm)
    sys.stdout.write(_report(calibration))
    sys.stdout.writelines(
        difflib.unified_diff(
            text.splitlines(keepends=True),
            new.splitlines(keepends=True),
            fromfile=str(rig_path),
            tofile=str(out),
        )
    )
    if not args.dry_run:
        try:
            out.write_text(new, encoding="utf-8")
        except OSError as err:  # checked writable at the start; gone since (a full disk)
            raise InputError(f"cannot write {out}: {err.strerror}") from err
        table = "operator" if args.arm is None else f"arm.{args.arm}.operator"
        sys.stdout.write(f"wrote [{table}] to {out}\n")
    return 0


#: A posture is prompted again this many times before the command gives up.
ATTEMPTS = 3


def _hold_with_retries(
    source: Any, posture: ReferencePosture, settle_s: float, hold_s: float
) -> PostureSample:
    for attempt in range(1, ATTEMPTS + 1):
        try:
            return hold_posture(source, posture, settle_s=settle_s, hold_s=hold_s, say=_tell)
        except CalibrationError as err:
            if attempt == ATTEMPTS:
                raise
            _tell(f"{err}; again ({attempt + 1} of {ATTEMPTS})")
    raise AssertionError("unreachable")


def _tell(text: str) -> None:
    sys.stderr.write(f"armik: {text}\n")
    sys.stderr.flush()


#: Shoulder to wrist, a person's arm (children to tall adults), metres: outside it, the fit says
#: the device's positions are in other units (the scale then makes up for them).
PERSON_ARM_RANGE_M = (0.3, 1.0)


def _report(c: OperatorCalibration) -> str:
    shoulder = ", ".join(f"{x:+.3f}" for x in c.shoulder_m)
    turned = math.degrees(Rotation.from_matrix(c.R_body_device).magnitude())
    low, high = PERSON_ARM_RANGE_M
    units = (
        ""
        if low <= c.operator_arm_m <= high
        else f"note               a person's arm is {low}-{high} m: the device's positions are "
        f"not in metres (the scale {c.scale:.4g} makes up for it in [operator])\n"
    )
    return (
        f"operator arm       {c.operator_arm_m:.3f} m (shoulder to wrist), scale {c.scale:.3f}\n"
        + units
        + f"shoulder (device)  [{shoulder}] m\n"
        f"device turned      {turned:.1f}° from the body frame\n"
        f"fit                wrists within {c.position_residual_m * 100:.1f} cm, hands within "
        f"{math.degrees(c.orientation_residual_rad):.1f}°\n"
    )
