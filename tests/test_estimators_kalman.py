"""The scalar Kalman filter / EKF estimator checked against an independent oracle (filterpy).

The paper's EKF (section 5.1): state = the true RSSI, observation model 1, process-noise
covariance Q (1 in the paper), observation-noise covariance R as a parameter. Our filter
starts at x0 = first reading, P0 = R, then predicts (P += Q) and updates on every reading.
"""

from __future__ import annotations

import numpy as np
import pytest

filterpy_kalman = pytest.importorskip("filterpy.kalman")

from hotcold.estimators import ESTIMATORS, estimator_add, estimator_value  # noqa: E402
from hotcold.policies import ControllerBatch, PolicyConfig  # noqa: E402
from hotcold.policies.hotcold import FOLLOWER as HOTCOLD  # noqa: E402
from hotcold.radio import RadioConfig  # noqa: E402


def _oracle(readings: np.ndarray, q: float, r: float) -> np.ndarray:
    """filterpy's estimate after each valid reading (NaN = missing reading, skipped)."""
    kf = None
    out = np.full(len(readings), np.nan)
    last = np.nan
    for k, z in enumerate(readings):
        if not np.isnan(z):
            if kf is None:
                kf = filterpy_kalman.KalmanFilter(dim_x=1, dim_z=1)
                kf.x = np.array([[z]])
                kf.P = np.array([[r]])
                kf.F = np.array([[1.0]])
                kf.H = np.array([[1.0]])
                kf.Q = np.array([[q]])
                kf.R = np.array([[r]])
            else:
                kf.predict()
                kf.update(np.array([[z]]))
            last = float(kf.x[0, 0])
        out[k] = last
    return out


def _readings(rng: np.random.Generator, n: int) -> np.ndarray:
    trend = np.cumsum(rng.normal(0.0, 0.5, n)) - 60.0
    return trend + rng.normal(0.0, 3.0, n)


def _records(q: float, r: float) -> tuple[np.ndarray, np.ndarray]:
    params = np.zeros(1, dtype=HOTCOLD.params_dtype())
    params["estimator"] = ESTIMATORS["kalman"]
    params["kalman_q"] = q
    params["kalman_r"] = r
    return params, np.zeros(1, dtype=HOTCOLD.state_dtype())


@pytest.mark.parametrize("q", [1.0, 0.1, 7.5])
@pytest.mark.parametrize("r", [0.25, 1.0, 4.0, 64.0])
def test_estimator_functions_match_filterpy(q: float, r: float) -> None:
    rng = np.random.default_rng(int(q * 100 + r * 10))
    params, state = _records(q, r)
    sws = 5
    window = np.zeros(sws)
    z = _readings(rng, 200)
    expected = _oracle(z, q, r)
    count = 0
    for k, reading in enumerate(z):
        estimator_add(params[0], state[0], window, count, reading)
        count += 1
        assert state["kf_x"][0] == pytest.approx(expected[k], rel=1e-12, abs=1e-9)
        if count == sws:
            # the window's value is the filter's estimate after the window's last reading
            value = estimator_value(params[0], state[0], window, count)
            assert value == pytest.approx(expected[k], rel=1e-12, abs=1e-9)
            count = 0


def test_variance_matches_filterpy() -> None:
    q, r = 1.0, 4.0
    z = _readings(np.random.default_rng(3), 50)
    kf = filterpy_kalman.KalmanFilter(dim_x=1, dim_z=1)
    kf.x = np.array([[z[0]]])
    kf.P = np.array([[r]])
    kf.F = kf.H = np.array([[1.0]])
    kf.Q = np.array([[q]])
    kf.R = np.array([[r]])
    params, state = _records(q, r)
    window = np.zeros(len(z))
    for k, reading in enumerate(z):
        estimator_add(params[0], state[0], window, k, reading)
        if k > 0:
            kf.predict()
            kf.update(np.array([[reading]]))
        assert state["kf_p"][0] == pytest.approx(float(kf.P[0, 0]), rel=1e-12)


@pytest.mark.parametrize("variant", ["algorithm1", "reference"])
def test_controller_batch_matches_filterpy(variant: str) -> None:
    """Vectorised: a batch of robots, each with its own sequence and missing readings."""
    n, steps, q, r = 6, 120, 1.0, 2.5
    rng = np.random.default_rng(11)
    z = np.stack([_readings(rng, steps) for _ in range(n)])
    z[rng.random(z.shape) < 0.1] = np.nan  # lost readings leave the filter untouched
    policy = PolicyConfig(
        sws=3, estimator="kalman", kalman_q=q, kalman_r=r, halt_dbm=50.0, variant=variant
    )
    ctl = ControllerBatch(policy, RadioConfig().link_budget(), n=n)
    expected = np.stack([_oracle(z[i], q, r) for i in range(n)])
    for k in range(steps):
        ctl.step(z[:, k])
        got = ctl._state["kf_x"]
        seen = ~np.isnan(expected[:, k])
        np.testing.assert_allclose(got[seen], expected[seen, k], rtol=1e-12, atol=1e-9)
