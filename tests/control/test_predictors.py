"""Predictors on synthetic grasp trajectories: constant motion, speed changes, outliers."""

import numpy as np
import pytest

from dyngrasp.config import KalmanConfig
from filterpy.common import Q_discrete_white_noise

from dyngrasp.control.predictors import (KalmanPredictor, MomentumPredictor, make_predictor,
                                         process_noise, unwrap_half_turn)

DT = 1 / 30


def trajectory(speed_fn, n: int, rng=None, noise_m: float = 0.0):
    """(t, p, yaw) samples of a point moving along x with speed speed_fn(t), frame rate DT."""
    x, out = 0.0, []
    for k in range(n):
        t = k * DT
        x += speed_fn(t) * DT
        p = np.array([0.4 + x, 0.1, -0.2])
        if rng is not None:
            p = p + rng.normal(0.0, noise_m, 3)
        out.append((t, p, 0.2))
    return out


def feed(pred, samples):
    for t, p, yaw in samples:
        pred.update(t, p, yaw)


@pytest.mark.parametrize("name", ["momentum", "kalman"])
def test_constant_velocity_is_extrapolated(name):
    pred = make_predictor(name, 10, KalmanConfig())
    samples = trajectory(lambda t: 0.15, 40)
    feed(pred, samples)
    t_last, p_last, _ = samples[-1]
    out = pred.predict(t_last + 0.5)
    assert out.position[0] == pytest.approx(p_last[0] + 0.15 * 0.5, abs=2e-3)
    assert out.velocity[0] == pytest.approx(0.15, abs=0.01)
    assert out.yaw == pytest.approx(0.2, abs=1e-3)


def test_single_sample_predicts_standing_still():
    pred = MomentumPredictor()
    pred.update(0.0, np.array([0.5, 0.0, -0.2]), 0.3)
    out = pred.predict(1.0)
    assert np.allclose(out.position, [0.5, 0.0, -0.2]) and np.allclose(out.velocity, 0.0)


def speed_step(t):
    """A fish that swims at 0.05 m/s and speeds up to 0.2 m/s at t = 1 s."""
    return 0.05 if t < 1.0 else 0.2


def test_kalman_adapts_to_a_speed_change_faster_than_momentum():
    """Six frames (0.2 s) after the fish speeds up, predicting 0.4 s ahead: the paper's
    momentum still averages the old speed over its buffer (its failure analysis), Kalman has
    mostly caught up. Mean over seeded noise; at steady speed momentum is as good (see README)."""
    truth = trajectory(speed_step, 36 + 12)
    errors = {"momentum": [], "kalman": []}
    for seed in range(10):
        samples = trajectory(speed_step, 36, np.random.default_rng(seed), noise_m=0.002)
        for name in errors:
            pred = make_predictor(name, 10, KalmanConfig())
            feed(pred, samples)
            errors[name].append(abs(pred.predict(truth[-1][0]).position[0] - truth[-1][1][0]))
    assert np.mean(errors["kalman"]) < 0.6 * np.mean(errors["momentum"])
    assert np.mean(errors["kalman"]) < 0.012


def test_kalman_handles_variable_frame_intervals():
    pred = KalmanPredictor()
    t = 0.0
    stamps = np.cumsum(np.tile([0.02, 0.05, 0.1, 0.033], 10))
    for t in stamps:
        pred.update(float(t), np.array([0.4 + 0.1 * t, 0.0, -0.2]), 0.0)
    assert pred.predict(float(t) + 0.3).position[0] == pytest.approx(0.4 + 0.1 * (t + 0.3), abs=3e-3)


def test_kalman_gates_an_outlier_then_restarts_on_persistent_jump():
    pred = KalmanPredictor(KalmanConfig(max_gated=3))
    samples = trajectory(lambda t: 0.1, 20)
    feed(pred, samples)
    t, p, _ = samples[-1]
    jumped = p + np.array([0.0, 0.15, 0.0])   # another fish's grasp, 15 cm away
    assert pred.update(t + DT, jumped, 0.2) is False
    assert pred.predict(t + DT).position[1] == pytest.approx(0.1, abs=1e-3)
    assert pred.update(t + 2 * DT, jumped, 0.2) is False
    assert pred.update(t + 3 * DT, jumped, 0.2) is True      # evidence wins: restart there
    assert pred.predict(t + 3 * DT).position[1] == pytest.approx(0.25, abs=1e-6)
    assert pred.rejected == 3


def test_constant_acceleration_model_follows_acceleration():
    accel = lambda t: 0.05 + 0.2 * t  # noqa: E731
    samples = trajectory(accel, 30)
    truth = trajectory(accel, 30 + 9)
    ca = KalmanPredictor(KalmanConfig(model="ca", accel_noise=0.5))
    cv = KalmanPredictor(KalmanConfig(model="cv"))
    feed(ca, samples)
    feed(cv, samples)
    err = {k: abs(p.predict(truth[-1][0]).position[0] - truth[-1][1][0])
           for k, p in (("ca", ca), ("cv", cv))}
    assert err["ca"] < err["cv"]


@pytest.mark.parametrize("yaw,ref,expect", [(3.1, -3.1, 3.1 - np.pi - np.pi + np.pi),
                                            (0.1, 3.0, 0.1 + np.pi), (-1.5, 1.6, -1.5 + np.pi),
                                            (0.3, 0.2, 0.3)])
def test_unwrap_half_turn(yaw, ref, expect):
    out = unwrap_half_turn(yaw, ref)
    assert abs(out - ref) <= np.pi / 2 + 1e-12
    assert np.isclose(np.cos(2 * out), np.cos(2 * yaw)) and np.isclose(np.sin(2 * out), np.sin(2 * yaw))


def test_unknown_predictor_is_named():
    with pytest.raises(ValueError, match="unknown predictor 'lstm'"):
        make_predictor("lstm", 10, KalmanConfig())


def test_kalman_height_follows_slower_than_the_plane():
    """Fish keep their depth: a grasp height jittering by 1 cm frame to frame makes no
    vertical speed to speak of, while the same jitter across the plane does move x."""
    kf = KalmanPredictor(KalmanConfig())
    for k in range(30):
        j = 0.01 * (-1) ** k
        kf.update(0.1 * k, np.array([0.4 + j, 0.0, -0.2 + j]), 0.0)
    v = kf.predict(2.9).velocity
    assert abs(v[2]) < 0.3 * abs(v[0])


def arc(n: int, speed: float = 0.1, yaw_rate: float = 1.0, start_yaw: float = 0.3):
    """(t, p, yaw) of a fish swimming along its body on a circle, at frame rate DT."""
    r = speed / yaw_rate
    out = []
    for k in range(n):
        t = k * DT
        yaw = start_yaw + yaw_rate * t
        centre = np.array([0.4 - r * np.sin(start_yaw), 0.1 + r * np.cos(start_yaw)])
        xy = centre + r * np.array([np.sin(yaw), -np.cos(yaw)])
        out.append((t, np.array([*xy, -0.2]), yaw))
    return out


def test_along_axis_follows_a_turning_fish_better_than_free():
    """0.4 s ahead of a fish on a 10 cm circle, the unicycle extrapolation lands nearer
    than the straight line of the free filter (the body axis is measured, yaw modulo pi)."""
    samples, truth = arc(30), arc(30 + 12)
    err = {}
    for motion in ("free", "along_axis"):
        pred = KalmanPredictor(KalmanConfig(motion=motion))
        for t, p, yaw in samples:
            pred.update(t, p, yaw + np.pi * (t > 0.5))   # the axis flips: a line, not a heading
        out = pred.predict(truth[-1][0])
        err[motion] = float(np.linalg.norm(out.position[:2] - truth[-1][1][:2]))
    assert err["along_axis"] < 0.3 * err["free"]
    assert err["along_axis"] < 0.005


def test_across_noise_keeps_the_sharp_component():
    """A turning fish measured 3 cm off along its body, exactly across it: with
    across_noise_m the estimate keeps to the body's line, isotropic noise smooths it off."""
    rng = np.random.default_rng(0)
    samples = arc(45, speed=0.08, yaw_rate=1.2)
    errs = {}
    for across in (None, 0.003):
        pred = KalmanPredictor(KalmanConfig(position_noise_m=0.03, accel_noise=0.3, across_noise_m=across))
        off = []
        for t, p, yaw in samples:
            u = np.array([np.cos(yaw), np.sin(yaw), 0.0])
            pred.update(t, p + rng.normal(0, 0.03) * u, yaw)
            n = np.array([-u[1], u[0]])
            off.append(abs((pred.predict(t).position - p)[:2] @ n))
        errs[across] = np.mean(off[15:])
    assert errs[0.003] < 0.5 * errs[None]


def test_a_measured_speed_moves_a_filter_its_positions_cannot():
    """Centres stuck in place (the view slides along a swimming body) and the body's speed
    measured at 10 cm/s: with speed_noise_mps the filter takes the speed; a wild one is refused."""
    x = np.array([1.0, 0.0])
    for noise, expect in ((None, 0.0), (0.03, 0.1)):
        pred = KalmanPredictor(KalmanConfig(position_noise_m=0.03, accel_noise=0.3, motion="along_axis",
                                            speed_noise_mps=noise))
        for k in range(12):
            pred.update(0.1 * k, np.array([0.5, 0.0, -0.2]), 0.0, (0.1, x))
        assert pred.predict(1.1).velocity[0] == pytest.approx(expect, abs=0.03)
    before = pred.predict(1.1).velocity[0]
    pred.update(1.2, np.array([0.5, 0.0, -0.2]), 0.0, (3.0, x))    # a tip merged with a neighbour's
    assert pred.rejected_speeds == 1
    assert pred.predict(1.2).velocity[0] == pytest.approx(before, abs=0.01)


# --- the IMM predictor on hand-made tracks (15 Hz, 5 mm noise, a body swimming along its yaw) ---

IMM_DT = 1 / 15
FISH_KALMAN = KalmanConfig(position_noise_m=0.01, accel_noise=0.3, yaw_noise_rad=0.1,
                           yaw_accel_noise=0.5, motion="along_axis")


def swim(turn_rate, n: int, seed: int = 0, speed: float = 0.15):
    """(t, p, yaw) of a body swimming at `speed` along its yaw, turning at turn_rate(t) rad/s."""
    rng = np.random.default_rng(seed)
    p, yaw, out = np.array([0.4, 0.0, -0.2]), 0.0, []
    for k in range(n):
        t = k * IMM_DT
        yaw += turn_rate(t) * IMM_DT
        p = p + speed * IMM_DT * np.array([np.cos(yaw), np.sin(yaw), 0.0])
        out.append((t, p + rng.normal(0, 0.005, 3) * [1, 1, 0.2], yaw + rng.normal(0, 0.05), p.copy(), yaw))
    return out


def imm():
    return make_predictor("imm", 10, FISH_KALMAN)


def test_imm_weights_the_manoeuvre_model_as_a_turn_begins_and_the_cruise_model_on_a_straight_run():
    """A turn that starts at t = 1 s: the manoeuvre model takes over within half a second,
    then hands back once the new yaw rate is in the state; a straight run stays on cruise."""
    peaks = {}
    for name, rate in (("straight", lambda t: 0.0), ("turn", lambda t: 0.0 if t < 1.0 else 2.0)):
        pred, after = imm(), []
        for t, p, y, *_ in swim(rate, 40):
            pred.update(t, p, y)
            if t >= 1.0:
                after.append(pred.weights[1])
        peaks[name] = max(after[:8])
        assert pred.weights[0] > 0.6                          # cruise again, at the end
    assert peaks["straight"] < 0.3 < 0.7 < peaks["turn"]


def prediction_errors(rate, seeds: int, scored) -> dict[str, float]:
    """Mean horizontal error 0.4 s (6 frames) ahead, IMM and the single cruise-model Kalman
    filter, over seeded tracks, at the frames scored(k, t) picks."""
    errors = {"imm": [], "kalman": []}
    for seed in range(seeds):
        track = swim(rate, 40, seed)
        preds = {"imm": imm(), "kalman": make_predictor("kalman", 10, FISH_KALMAN)}
        for k, (t, p, y, *_) in enumerate(track):
            for name, pred in preds.items():
                pred.update(t, p, y)
                if k + 6 < len(track) and scored(k, t):
                    errors[name].append(np.linalg.norm(pred.predict(track[k + 6][0]).position[:2]
                                                       - track[k + 6][3][:2]))
    return {name: float(np.mean(e)) for name, e in errors.items()}


@pytest.mark.parametrize("turn", ["constant", "after_a_straight_run"])
def test_imm_predicts_a_turning_body_better_than_constant_velocity(turn):
    """0.4 s ahead (the catch's horizon), over the frames after the turn has begun."""
    rate = (lambda t: 1.5) if turn == "constant" else (lambda t: 0.0 if t < 1.0 else 2.0)
    e = prediction_errors(rate, 6, lambda k, t: t >= 1.2)
    assert e["imm"] < (0.98 if turn == "constant" else 0.6) * e["kalman"]


def test_imm_holds_a_straight_run_as_well_as_constant_velocity_and_gives_a_covariance():
    e = prediction_errors(lambda t: 0.0, 4, lambda k, t: k >= 10)
    assert e["imm"] < 1.3 * e["kalman"]
    pred = imm()
    track = swim(lambda t: 0.0, 40)
    for t, p, y, *_ in track:
        pred.update(t, p, y)
    out = pred.predict(track[-1][0] + 0.4)
    assert out.covariance.shape == (3, 3) and np.all(np.linalg.eigvalsh(out.covariance) > 0)
    assert out.covariance[0, 0] > pred.predict(track[-1][0]).covariance[0, 0]   # grows ahead


@pytest.mark.parametrize("order", [2, 3])
@pytest.mark.parametrize("dt", [0.0, 0.002, 0.07, 1.5])
def test_process_noise_is_filterpys_block_per_axis(order, dt):
    sigmas = (0.3, 0.3, 0.1, 0.7)     # x, y, z, yaw
    Q = process_noise(order, dt, 0.3, 0.1, 0.7)
    for axis, sigma in enumerate(sigmas):
        idx = [axis + 4 * j for j in range(order)]
        expected = Q_discrete_white_noise(dim=order, dt=max(dt, 1e-6), var=sigma ** 2)
        np.testing.assert_allclose(Q[np.ix_(idx, idx)], expected, rtol=1e-12, atol=0)
    off = np.ones_like(Q, bool)
    for axis in range(4):
        idx = [axis + 4 * j for j in range(order)]
        off[np.ix_(idx, idx)] = False
    assert not Q[off].any()      # axes are independent
