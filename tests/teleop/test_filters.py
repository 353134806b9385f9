from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from armik.errors import ConfigError
from armik.teleop.filters import (
    OneEuroParams,
    OneEuroRotation,
    OneEuroVector,
    PoseFilter,
    PoseFilterParams,
)
from armik.teleop.pose import HandPose

RATE_HZ = 100.0


def run_vector(params: OneEuroParams, signal: np.ndarray, dt: float = 1.0 / RATE_HZ) -> np.ndarray:
    f = OneEuroVector(params)
    return np.array([f.update(i * dt, x) for i, x in enumerate(signal)])


def test_constant_input_gives_the_input(rng: np.random.Generator) -> None:
    x = rng.normal(size=3)
    out = run_vector(OneEuroParams(1.0, 5.0, 1.0), np.tile(x, (200, 1)))
    np.testing.assert_array_equal(out, np.tile(x, (200, 1)))


def test_first_sample_passes_through() -> None:
    f = OneEuroVector(OneEuroParams())
    np.testing.assert_array_equal(f.update(3.0, np.array([1.0, 2.0, 3.0])), [1.0, 2.0, 3.0])


def test_step_output_is_bounded_by_the_inputs_and_converges() -> None:
    signal = np.array([[0.0, 0.0, 0.0]] * 10 + [[0.1, -0.2, 0.05]] * 300)
    out = run_vector(OneEuroParams(1.0, 5.0, 1.0), signal)
    lo, hi = signal.min(axis=0), signal.max(axis=0)
    assert np.all(out >= lo - 1e-15) and np.all(out <= hi + 1e-15)
    # Monotone approach to the new value, no overshoot, and it gets there.
    progress = out[10:, 0]
    assert np.all(np.diff(progress) >= -1e-15)
    np.testing.assert_allclose(out[-1], signal[-1], atol=1e-4)
    # It does filter: the first step sample is not the input.
    assert 0.0 < out[10, 0] < 0.1


def ramp_lag_m(beta: float) -> float:
    """How far the output trails a 0.5 m/s ramp after 4 s, metres."""
    t = np.arange(400) / RATE_HZ
    ramp = np.stack([0.5 * t, 0 * t, 0 * t], axis=1)  # 0.5 m/s
    out = run_vector(OneEuroParams(1.0, beta, 1.0), ramp)
    error = np.abs(ramp[:, 0] - out[:, 0])
    return float(error[-1])


def test_lag_decreases_with_beta() -> None:
    lags = [ramp_lag_m(beta) for beta in (0.0, 1.0, 5.0, 20.0)]
    assert lags == sorted(lags, reverse=True)
    assert lags[0] > 2.0 * lags[-1]


def test_non_positive_dt_is_ignored() -> None:
    f = OneEuroVector(OneEuroParams())
    f.update(1.0, np.zeros(3))
    first = f.update(1.01, np.ones(3))
    np.testing.assert_array_equal(f.update(1.01, 5 * np.ones(3)), first)
    np.testing.assert_array_equal(f.update(0.5, 5 * np.ones(3)), first)
    assert f.update(1.02, np.ones(3))[0] > first[0]  # resumes from the last accepted sample


def test_variable_dt_matches_the_time_constant() -> None:
    # With beta = 0 the filter is a first-order low-pass: one big step of dt behaves like the
    # analytic smoothing factor, whatever the sampling.
    p = OneEuroParams(2.0, 0.0, 1.0)
    f = OneEuroVector(p)
    f.update(0.0, np.zeros(1))
    out = f.update(0.05, np.ones(1))
    tau = 1.0 / (2 * math.pi * 2.0)
    assert out[0] == pytest.approx(1.0 / (1.0 + tau / 0.05))


@pytest.mark.parametrize(
    "kwargs",
    [{"min_cutoff_hz": 0.0}, {"min_cutoff_hz": math.nan}, {"beta": -1.0}, {"d_cutoff_hz": -2.0}],
    ids=["zero-cutoff", "nan-cutoff", "negative-beta", "negative-dcutoff"],
)
def test_params_are_validated(kwargs: dict[str, float]) -> None:
    with pytest.raises(ConfigError):
        OneEuroParams(**kwargs)


def angle_between(a: np.ndarray | Rotation, b: np.ndarray | Rotation) -> float:
    ma = a.as_matrix() if isinstance(a, Rotation) else a
    mb = b.as_matrix() if isinstance(b, Rotation) else b
    return float(Rotation.from_matrix(ma.T @ mb).magnitude())


def test_rotation_constant_input_gives_the_input() -> None:
    r = Rotation.from_euler("xyz", [0.4, -1.2, 2.5])
    f = OneEuroRotation(OneEuroParams())
    for i in range(100):
        assert angle_between(f.update(i / RATE_HZ, r), r) < 1e-12


def test_rotation_filter_treats_q_and_minus_q_alike() -> None:
    r = Rotation.from_euler("xyz", [0.4, -1.2, 2.5])
    flipped = Rotation.from_quat(-r.as_quat())
    f = OneEuroRotation(OneEuroParams())
    f.update(0.0, r)
    for i in range(1, 50):
        out = f.update(i / RATE_HZ, flipped if i % 2 else r)
        assert angle_between(out, r) < 1e-12


def test_rotation_step_of_179_degrees_goes_the_short_way_and_stays_on_the_geodesic() -> None:
    start = Rotation.identity()
    axis = np.array([0.0, 0.6, 0.8])
    target = Rotation.from_rotvec(math.radians(179.0) * axis)
    f = OneEuroRotation(OneEuroParams(1.0, 0.5, 1.0))
    f.update(0.0, start)
    previous = 0.0
    for i in range(1, 400):
        out = f.update(i / RATE_HZ, target)
        rotvec = Rotation.from_matrix(out).as_rotvec()
        angle = float(np.linalg.norm(rotvec))
        # On the geodesic from start to target, never beyond it, monotonically closer.
        np.testing.assert_allclose(rotvec / angle, axis, atol=1e-9)
        assert previous - 1e-12 <= angle <= math.radians(179.0) + 1e-12
        previous = angle
    assert angle_between(out, target) < 1e-3


def test_rotation_beyond_180_takes_the_shorter_way() -> None:
    target = Rotation.from_rotvec(math.radians(181.0) * np.array([0.0, 0.0, 1.0]))
    f = OneEuroRotation(OneEuroParams())
    f.update(0.0, Rotation.identity())
    out = f.update(0.01, target)
    assert Rotation.from_matrix(out).as_rotvec()[2] < 0.0  # towards −179°, not +181°


def pose(t: float, x: float, angle: float, enabled: bool = True) -> HandPose:
    return HandPose(
        t, np.array([x, 0.0, 0.0]), Rotation.from_rotvec([0, 0, angle]).as_matrix(), enabled
    )


def test_pose_filter_filters_both_and_keeps_time_and_enabled() -> None:
    f = PoseFilter()
    f.filter(pose(0.0, 0.0, 0.0))
    out = f.filter(pose(0.01, 0.1, 0.5, enabled=False))
    assert out.t_s == 0.01 and out.enabled is False
    assert 0.0 < out.position_m[0] < 0.1
    assert 0.0 < Rotation.from_matrix(out.R_body_hand).as_rotvec()[2] < 0.5


def test_pose_filter_disabled_passes_through() -> None:
    f = PoseFilter(PoseFilterParams(enabled=False))
    f.filter(pose(0.0, 0.0, 0.0))
    p = pose(0.01, 0.1, 0.5)
    assert f.filter(p) is p


def test_pose_filter_reset_passes_the_next_pose() -> None:
    f = PoseFilter()
    f.filter(pose(0.0, 0.0, 0.0))
    f.reset()
    out = f.filter(pose(0.01, 0.1, 0.5))
    assert out.position_m[0] == 0.1


def test_params_from_table() -> None:
    params = PoseFilterParams.from_table(
        {"enabled": False, "position": {"beta": 2.0}, "orientation": {"min_cutoff_hz": 0.8}}
    )
    assert params.enabled is False
    assert params.position == OneEuroParams(1.0, 2.0, 1.0)
    assert params.orientation == OneEuroParams(0.8, 0.5, 1.0)
    assert PoseFilterParams.from_table({}) == PoseFilterParams()


@pytest.mark.parametrize(
    ("table", "words"),
    [
        ({"enable": True}, "[filter]: unknown key 'enable'"),
        ({"position": {"betta": 1.0}}, "[filter.position]: unknown key 'betta'"),
        ({"position": {"beta": "2"}}, "[filter.position] beta"),
        ({"orientation": 3}, "[filter] orientation: must be a table"),
        ({"enabled": "yes"}, "[filter] enabled"),
        ({"position": {"min_cutoff_hz": -1.0}}, "min_cutoff_hz"),
    ],
    ids=["unknown", "unknown-sub", "str-value", "not-table", "str-enabled", "negative"],
)
def test_params_from_bad_table(table: dict[str, object], words: str) -> None:
    with pytest.raises(ConfigError) as info:
        PoseFilterParams.from_table(table)
    assert words in str(info.value)


def test_matches_the_one_euro_equations_step_by_step() -> None:
    # Scalar reference, written out from Casiez et al. 2012 with a 1-D signal.
    p = OneEuroParams(min_cutoff_hz=1.2, beta=3.0, d_cutoff_hz=0.8)
    samples = [(0.0, 0.0), (0.01, 0.05), (0.03, 0.02), (0.04, 0.09)]

    def alpha(fc: float, dt: float) -> float:
        tau = 1.0 / (2.0 * math.pi * fc)
        return 1.0 / (1.0 + tau / dt)

    f = OneEuroVector(p)
    x_hat, dx_hat, t_prev = samples[0][1], 0.0, samples[0][0]
    assert f.update(*_pair(samples[0]))[0] == x_hat
    for t, x in samples[1:]:
        dt = t - t_prev
        dx_hat = dx_hat + alpha(p.d_cutoff_hz, dt) * ((x - x_hat) / dt - dx_hat)
        x_hat = x_hat + alpha(p.min_cutoff_hz + p.beta * abs(dx_hat), dt) * (x - x_hat)
        t_prev = t
        assert f.update(*_pair((t, x)))[0] == pytest.approx(x_hat, rel=1e-12)


def _pair(sample: tuple[float, float]) -> tuple[float, np.ndarray]:
    return sample[0], np.array([sample[1]])


def test_a_sender_whose_clock_restarts_is_followed_again():
    # A review: a restarted sender (a reloaded WebXR page) sends t from 0 again; every later
    # sample was older than the last and ignored, so the arm stood still while "following".
    f = PoseFilter()
    R = np.eye(3)
    for k in range(50):
        f.filter(HandPose(100.0 + k * 0.01, np.array([0.0, 0.3, 0.0]), R))
    out = [f.filter(HandPose(k * 0.01, np.array([0.1 * k / 50, 0.3, 0.0]), R)) for k in range(50)]
    assert out[-1].position_m[0] > 0.05  # it moves with the new clock
    # A datagram a little out of order is still ignored, not taken as a restart.
    g = PoseFilter()
    g.filter(HandPose(1.0, np.zeros(3), R))
    late = g.filter(HandPose(0.99, np.array([0.5, 0.0, 0.0]), R))
    assert late.position_m[0] == 0.0


def test_a_pose_that_would_overflow_the_filter_never_breaks_it():
    from armik.teleop.pose import MessageFieldError, pose_from_json

    with pytest.raises(MessageFieldError, match="no hand position"):
        pose_from_json(
            '{"t": 1, "position": [1e308, 0, 0], "orientation": {"quat_wxyz": [1,0,0,0]}}'
        )
    with pytest.raises(MessageFieldError, match="no elbow position") as refused:  # not "hand"
        pose_from_json('{"t": 1, "position": [0, 0.3, 0], "elbow": [0, 0, 1e6], '
                       '"orientation": {"quat_wxyz": [1,0,0,0]}}')  # fmt: skip
    assert refused.value.field == "elbow"
    f = OneEuroVector(OneEuroParams())
    f.update(0.0, np.zeros(3))
    with np.errstate(over="ignore", invalid="ignore"):
        f.update(1e-300, np.full(3, 1e300))  # speed = 1e600: inf, then NaN
    assert np.all(np.isfinite(f.update(1.0, np.array([0.1, 0.2, 0.3]))))


def moving_poses(t_of, n=200, rate_hz=RATE_HZ):
    """A hand moving 1 mm a pose along x, arriving every 10 ms, stamped with ``t_of(k)``."""
    return [
        HandPose(t_of(k), np.array([0.001 * k, 0.3, -0.1]), np.eye(3), received_s=k / rate_hz)
        for k in range(n)
    ]


@pytest.mark.parametrize(
    "t_of",
    [lambda k: 5.0, lambda k: k / RATE_HZ - (0.5 if k >= 100 else 0.0)],
    ids=["t stuck", "t back 0.5 s"],
)
def test_a_sender_whose_t_sticks_or_goes_back_is_still_followed(t_of, caplog):
    # A review: a ROS bridge with use_sim_time and no /clock sent "t": 5.0 for ever; a second
    # browser took over with its page clock 0.5 s behind. The filter ignored every such pose
    # and the target stood still while the loop said "following".
    f = PoseFilter()
    out = [f.filter(p).position_m[0] for p in moving_poses(t_of)]
    reference = [PoseFilter().filter(p).position_m[0] for p in moving_poses(lambda k: k / 100)]
    np.testing.assert_allclose(out[-1], 0.199, atol=0.02)  # it kept up with the hand
    assert max(abs(a - b) for a, b in zip(out, reference, strict=True)) < 0.02
    assert sum("did not advance" in r.message for r in caplog.records) == 1
