"""The Kalman filter: smoothing of noisy positions, heading wrap-around, gaps and the MAVLink conversion."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from agent.estimator import Estimator, sample_from_mavlink
from common.frame import LocalFrame


def test_noisy_circle_is_smoothed() -> None:
    """A boat circling at r = 10 m, 2 m/s, with 0.7 m position noise (seeded): the filter's position error
    is below the noise and speed / yaw rate gives the radius within 5 %."""
    rng = np.random.default_rng(0)
    est = Estimator()
    v, r, dt = 2.0, 10.0, 0.25
    om = v / r
    errs, radii = [], []
    for k in range(400):
        t = k * dt
        a = om * t
        x, y = r * math.sin(a), r - r * math.cos(a)
        h = a
        st = est.update(
            t,
            x + rng.normal(0, 0.7),
            y + rng.normal(0, 0.7),
            v * math.cos(h),
            v * math.sin(h),
            (h + math.pi) % (2 * math.pi) - math.pi,
            om,
        )
        if k > 40:
            errs.append(math.hypot(st.x - x, st.y - y))
            radii.append(st.speed_mps / st.yaw_rate)
    assert np.sqrt(np.mean(np.square(errs))) < 0.7
    assert np.median(radii) == pytest.approx(r, rel=0.05)
    px, py, _ph = est.predict_pose(0.0)
    assert math.hypot(px - st.x, py - st.y) < 1e-9


def test_gap_resets_and_old_samples_are_ignored() -> None:
    """A gap longer than reset_gap_s restarts the filter at the new sample; an older sample changes nothing."""
    est = Estimator(reset_gap_s=5.0)
    est.update(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    before = est.update(1.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    assert est.update(0.5, 50.0, 50.0, 0.0, 0.0, 0.0, 0.0) == before
    st = est.update(20.0, 100.0, 5.0, 0.0, 1.0, 1.5, 0.0)
    assert (st.x, st.y, st.heading) == (100.0, 5.0, 1.5)


def test_mavlink_conversion() -> None:
    """GLOBAL_POSITION_INT vx is north, vy east (cm/s); ATTITUDE yaw is clockwise from north."""
    frame = LocalFrame(10.0, 59.0)
    gpi = SimpleNamespace(time_boot_ms=1500, lat=int(59.0 * 1e7), lon=int(10.0 * 1e7), vx=100, vy=200)
    att = SimpleNamespace(yaw=math.pi / 2, yawspeed=0.1)  # heading east, turning right
    s = sample_from_mavlink(gpi, att, frame)
    assert s.t == 1.5 and abs(s.x) < 0.01 and abs(s.y) < 0.01
    assert (s.vx, s.vy) == (2.0, 1.0)
    assert s.yaw == pytest.approx(0.0) and s.yaw_rate == pytest.approx(-0.1)
