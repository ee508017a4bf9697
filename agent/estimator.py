"""Boat state estimation: a linear Kalman filter (filterpy) over position, velocity, heading and yaw rate.

The state is ``[x, y, vx, vy, psi, omega]`` in the local frame: metres east/north, m/s east/north, the
heading psi in radians counter-clockwise from east (as ``common.types.Pose``) and the yaw rate omega in
rad/s counter-clockwise. Position/velocity follow a constant-velocity model and heading/yaw-rate a
constant-turn-rate model, each driven by white acceleration noise (so both blocks stay linear and the
filter is the plain ``filterpy.kalman.KalmanFilter``).

Inputs are plain typed records (``Sample``) so the filter is testable without sockets;
``sample_from_mavlink`` is the pure conversion of a GLOBAL_POSITION_INT + ATTITUDE pair:
GLOBAL_POSITION_INT gives lat/lon (degE7) and ``vx`` north / ``vy`` east (cm/s); ATTITUDE gives ``yaw``
(rad, clockwise from north, NED) and ``yawspeed`` (rad/s, clockwise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter

from common.frame import LocalFrame


def wrap_pi(angle: float) -> float:
    """Return ``angle`` (radians) wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class Sample:
    """One telemetry sample in the local frame (see the module docstring for axes and units)."""

    t: float  # seconds (autopilot boot time)
    x: float
    y: float
    vx: float
    vy: float
    yaw: float
    yaw_rate: float


@dataclass(frozen=True)
class BoatState:
    """The filtered state: position (m), ground velocity (m/s), speed, heading (rad) and yaw rate (rad/s)."""

    t: float
    x: float
    y: float
    vx: float
    vy: float
    speed_mps: float
    heading: float
    yaw_rate: float


@dataclass(frozen=True)
class EstimatorConfig:
    """Noise levels of the filter.

    Attributes
    ----------
    pos_sigma_m
        GLOBAL_POSITION_INT position noise, metres per axis (the EKF output; 1.5 m raw GPS noise
        low-passed over 1 s is about 0.5 m).
    vel_sigma_mps
        Velocity noise, m/s per axis.
    yaw_sigma_rad, yaw_rate_sigma_rad_s
        ATTITUDE noise.
    accel_sigma_mps2
        Process noise: unmodelled horizontal acceleration (speed changes, turns), m/s/s.
    yaw_accel_sigma_rad_s2
        Process noise: unmodelled yaw acceleration (turn entries and exits), rad/s/s.
    """

    pos_sigma_m: float = 0.7
    vel_sigma_mps: float = 0.15
    yaw_sigma_rad: float = 0.03
    yaw_rate_sigma_rad_s: float = 0.02
    accel_sigma_mps2: float = 0.8
    yaw_accel_sigma_rad_s2: float = 0.5

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"Expected {name} > 0, got {value!r}.")


class Estimator:
    """Kalman filter of the boat's state, fed with ``update(t, x, y, vx, vy, yaw, yaw_rate)``.

    Samples older than the last one are ignored (out-of-order datagrams); a gap longer than
    ``reset_gap_s`` (a link drop, an autopilot reboot: ``time_boot_ms`` restarts) re-initialises the
    filter from the sample.
    """

    def __init__(self, config: EstimatorConfig = EstimatorConfig(), reset_gap_s: float = 5.0) -> None:
        self.config = config
        self.reset_gap_s = reset_gap_s
        self.kf = KalmanFilter(dim_x=6, dim_z=6)
        self.kf.H = np.eye(6)
        c = config
        self.kf.R = np.diag(
            [c.pos_sigma_m**2] * 2
            + [c.vel_sigma_mps**2] * 2
            + [c.yaw_sigma_rad**2, c.yaw_rate_sigma_rad_s**2]
        )
        self.t: float | None = None

    def _init(self, s: Sample) -> None:
        self.kf.x = np.array([s.x, s.y, s.vx, s.vy, s.yaw, s.yaw_rate], dtype=float)
        self.kf.P = self.kf.R.copy() * 4.0
        self.t = s.t

    def _predict(self, dt: float) -> None:
        f = np.eye(6)
        f[0, 2] = f[1, 3] = f[4, 5] = dt
        q = np.zeros((6, 6))
        qa = Q_discrete_white_noise(2, dt, self.config.accel_sigma_mps2**2)
        q[np.ix_([0, 2], [0, 2])] = qa
        q[np.ix_([1, 3], [1, 3])] = qa
        q[np.ix_([4, 5], [4, 5])] = Q_discrete_white_noise(2, dt, self.config.yaw_accel_sigma_rad_s2**2)
        self.kf.predict(F=f, Q=q)

    def update(
        self, t: float, x: float, y: float, vx: float, vy: float, yaw: float, yaw_rate: float
    ) -> BoatState:
        """Fuse one sample (local-frame units of ``Sample``) and return the filtered state."""
        s = Sample(t, x, y, vx, vy, yaw, yaw_rate)
        if self.t is None or t - self.t > self.reset_gap_s or t < self.t - self.reset_gap_s:
            self._init(s)
            return self.state()
        if t <= self.t:
            return self.state()
        self._predict(t - self.t)
        self.t = t
        psi = float(self.kf.x[4])
        z = np.array([x, y, vx, vy, psi + wrap_pi(yaw - psi), yaw_rate])  # innovation of the wrapped heading
        self.kf.update(z)
        self.kf.x[4] = wrap_pi(float(self.kf.x[4]))
        return self.state()

    def update_sample(self, s: Sample) -> BoatState:
        """``update`` from a ``Sample``."""
        return self.update(s.t, s.x, s.y, s.vx, s.vy, s.yaw, s.yaw_rate)

    def state(self) -> BoatState:
        """Return the current estimate (raises ``RuntimeError`` before the first sample)."""
        if self.t is None:
            raise RuntimeError("Expected at least one sample before reading the state.")
        x, y, vx, vy, psi, om = (float(v) for v in self.kf.x.ravel())
        return BoatState(self.t, x, y, vx, vy, math.hypot(vx, vy), wrap_pi(psi), om)

    def predict_pose(self, horizon_s: float) -> tuple[float, float, float]:
        """Return ``(x, y, heading)`` expected ``horizon_s`` seconds ahead on the current arc.

        The replanner starts the new route there, so the boat is not behind its new start after the
        planning and upload time.
        """
        st = self.state()
        v, om, h = st.speed_mps, st.yaw_rate, st.heading
        course = math.atan2(st.vy, st.vx) if v > 0.2 else h
        if abs(om) < 1e-4:
            return st.x + v * horizon_s * math.cos(course), st.y + v * horizon_s * math.sin(course), h
        r = v / om
        c1 = course + om * horizon_s
        x = st.x + r * (math.sin(c1) - math.sin(course))
        y = st.y - r * (math.cos(c1) - math.cos(course))
        return x, y, wrap_pi(h + om * horizon_s)


def sample_from_mavlink(gpi: Any, att: Any, frame: LocalFrame) -> Sample:
    """Convert a GLOBAL_POSITION_INT and the latest ATTITUDE to a local-frame ``Sample`` (pure).

    Parameters
    ----------
    gpi
        GLOBAL_POSITION_INT (``time_boot_ms``, ``lat``/``lon`` degE7, ``vx`` north / ``vy`` east cm/s).
    att
        ATTITUDE (``yaw`` rad clockwise from north, ``yawspeed`` rad/s clockwise).
    frame
        The route's local frame.
    """
    x, y = frame.to_local_xy(np.array([gpi.lon * 1e-7]), np.array([gpi.lat * 1e-7]))
    return Sample(
        gpi.time_boot_ms / 1000.0,
        float(x[0]),
        float(y[0]),
        gpi.vy / 100.0,
        gpi.vx / 100.0,
        wrap_pi(math.pi / 2 - att.yaw),
        -float(att.yawspeed),
    )
