"""The compiled pose estimator against a filterpy reference, step by step.

``k11_core.lc.estimator`` runs the EKF arithmetic as numba kernels (``_ekf_kernels``).
This file keeps the estimator as it was before, built on filterpy's
``ExtendedKalmanFilter`` (``ReferenceEstimator``: the old ``_PoseEkf`` and the old
numpy measurement, gate and update code), feeds it the readings the new one gets
and asserts that state and covariance agree to RTOL at every step, and that the
same channels are used and rejected. So filterpy stays a cross-check of the kernels.

Agreement measure (per step, all elements): |x_new - x_ref| <= RTOL * max(|x_ref|, sigma),
heading difference wrapped; |P_new - P_ref| <= RTOL * sqrt(P_ii P_jj) (the scale of the
covariance entry). Rounding differences (BLAS vs loops, LAPACK inverse vs Gauss-Jordan)
are ~1e-15 relative and the filter does not amplify them; 1e-9 leaves a wide margin.
"""
import math

import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter

from k11_core.faults import WHEELS, FaultInjection
from k11_core.lc import (
    EstimatorNoise,
    LocomotionController,
    PlanWaypoint,
    PoseEstimate,
    PoseEstimator,
    SensorGeometry,
    gps_to_local,
    plan_from_mission,
)
from k11_core.mission import load_reference_mission, shortest_open_tour
from k11_core.rover import RoverParameters, Simulator

RTOL = 1e-9
DT_S = 0.05
N_STEPS = 3000


# ---------------------------------------------------------------- the filterpy reference
_X, _Y, _TH, _V, _W = range(5)
_LEFT = [WHEELS.index('FL'), WHEELS.index('BL')]
_RIGHT = [WHEELS.index('FR'), WHEELS.index('BR')]


def ref_wrap_angle(angle_rad):
    return (np.asarray(angle_rad) + math.pi) % (2.0 * math.pi) - math.pi


def ref_odometry_speed(wheel_speed_rad_s, wheel_radius_m):
    w = np.asarray(wheel_speed_rad_s, dtype=float)
    sides = []
    for idx in (_LEFT, _RIGHT):
        vals = w[idx]
        vals = vals[np.isfinite(vals)]
        if vals.size == 0:
            return math.nan
        sides.append(float(vals.mean()))
    return wheel_radius_m * 0.5 * (sides[0] + sides[1])


def ref_magnetometer_heading(mag_x_ut, mag_y_ut, geo):
    return float(ref_wrap_angle(math.atan2(mag_x_ut, mag_y_ut) - geo.mag_declination_rad))


class _RefEkf(ExtendedKalmanFilter):
    """filterpy EKF with the nonlinear unicycle prediction (eqs 7-9), midpoint heading."""

    def __init__(self):
        super().__init__(dim_x=5, dim_z=5)
        self.dt_s = 0.0

    def predict_x(self, u=0):
        x = self.x
        th, v = x[_TH], x[_V]
        dt = self.dt_s
        th_mid = th + 0.5 * x[_W] * dt
        self.x = np.array([x[_X] + v * math.cos(th_mid) * dt, x[_Y] + v * math.sin(th_mid) * dt,
                           float(ref_wrap_angle(th + x[_W] * dt)), v, x[_W]])


class ReferenceEstimator:
    """PoseEstimator before the compiled kernels (filterpy EKF, numpy per reading)."""

    def __init__(self, x0, P0, noise, geometry, t0_s=None, fuse_repeated_gps=False,
                 innovation_gate_sigma=5.0, excluded_channels=()):
        self.innovation_gate_sigma = innovation_gate_sigma
        self.excluded = frozenset(excluded_channels)
        self.noise = noise
        self.geometry = geometry
        self._r_std = noise.measurement_std()
        self.ekf = _RefEkf()
        x0 = np.array(x0, dtype=float)
        x0[_TH] = float(ref_wrap_angle(x0[_TH]))
        self.ekf.x = x0
        self.ekf.P = np.array(P0, dtype=float)
        self.t_s = t0_s
        self.used, self.rejected = (), ()
        self.fuse_repeated_gps = fuse_repeated_gps
        self.last_gps = None

    @classmethod
    def like(cls, est: PoseEstimator):
        """A reference in the same state as a freshly made PoseEstimator."""
        e = est.estimate()
        ref = cls([e.x_m, e.y_m, e.theta_rad, e.v_m_s, e.omega_rad_s], e.covariance, est.noise,
                  est.geometry, est.t_s, est.fuse_repeated_gps, est.innovation_gate_sigma,
                  est.excluded_channels)
        ref.last_gps = est._last_gps
        return ref

    def set_excluded_channels(self, channels):
        self.excluded = frozenset(channels)

    def estimate(self):
        x = self.ekf.x
        return PoseEstimate(math.nan if self.t_s is None else float(self.t_s),
                            float(x[_X]), float(x[_Y]), float(x[_TH]), float(x[_V]),
                            float(x[_W]), self.ekf.P.copy(), self.used, self.rejected)

    def predict(self, t_s):
        if not math.isfinite(t_s):
            return
        if self.t_s is None:
            self.t_s = t_s
            return
        dt = t_s - self.t_s
        if dt <= 0.0:
            return
        ekf = self.ekf
        th, v = ekf.x[_TH], ekf.x[_V]
        th_mid = th + 0.5 * ekf.x[_W] * dt
        c, s = math.cos(th_mid), math.sin(th_mid)
        F = np.eye(5)
        F[_X, _TH] = -v * s * dt
        F[_Y, _TH] = v * c * dt
        F[_X, _V] = c * dt
        F[_Y, _V] = s * dt
        F[_X, _W] = -0.5 * v * s * dt * dt
        F[_Y, _W] = 0.5 * v * c * dt * dt
        F[_TH, _W] = dt
        ekf.F = F
        ekf.Q = self.noise.process_covariance(dt)
        ekf.dt_s = dt
        x_prior, P_prior = ekf.x.copy(), ekf.P.copy()
        ekf.predict()
        if not (np.all(np.isfinite(ekf.x)) and np.all(np.isfinite(ekf.P))):
            ekf.x, ekf.P = x_prior, P_prior
        self.t_s = t_s

    def update(self, reading, t_s=None):
        stamp = reading.stamp_s if math.isfinite(reading.stamp_s) else t_s
        if stamp is not None:
            self.predict(float(stamp))
        z, rows, cols, used, rejected = [], [], [], [], []
        for name, gz, grows, gcols in self._measurements(reading):
            if name in ('gps', 'mag') and not self._passes_gate(gz, grows, gcols):
                rejected.append(name)
                continue
            z += gz
            rows += grows
            cols += gcols
            used.append(name)
        if rows:
            self._fuse(np.array(z), rows, cols)
        self.used, self.rejected = tuple(used), tuple(rejected)
        return self.estimate()

    def _passes_gate(self, z, rows, cols):
        if self.innovation_gate_sigma is None:
            return True
        y = np.array(z) - self.ekf.x[cols]
        y[np.array(cols) == _TH] = ref_wrap_angle(y[np.array(cols) == _TH])
        S = self.ekf.P[np.ix_(cols, cols)] + np.diag(self._r_std[rows] ** 2)
        return float(y @ np.linalg.solve(S, y)) <= self.innovation_gate_sigma ** 2

    def _measurements(self, reading):
        geo, off, groups = self.geometry, self.excluded, []
        lat, lon = reading.gps_latitude_deg, reading.gps_longitude_deg
        if math.isfinite(lat) and math.isfinite(lon) and not (
                'gps_latitude' in off or 'gps_longitude' in off) and (
                self.fuse_repeated_gps or (lat, lon) != self.last_gps):
            self.last_gps = (lat, lon)
            x, y = gps_to_local(lat, lon, geo)
            groups.append(('gps', [x, y], [0, 1], [_X, _Y]))
        mag = np.asarray(reading.mag_ut, dtype=float)
        if mag.size >= 2 and math.isfinite(mag[0]) and math.isfinite(mag[1]) \
                and (mag[0] != 0.0 or mag[1] != 0.0) and not ('mag_x' in off or 'mag_y' in off):
            groups.append(('mag', [ref_magnetometer_heading(mag[0], mag[1], geo)], [2], [_TH]))
        wheels = np.asarray(reading.wheel_speed_rad_s, dtype=float)
        if off:
            wheels = np.array([math.nan if f'wheel_speed_{w}' in off else s
                               for w, s in zip(WHEELS, wheels)])
        plausible = np.abs(wheels) <= self.noise.max_plausible_wheel_speed_rad_s
        if not np.all(plausible):
            wheels = np.where(plausible, wheels, math.nan)
        v = ref_odometry_speed(wheels, geo.wheel_radius_m)
        if math.isfinite(v):
            groups.append(('odometry', [v], [3], [_V]))
        gyro = np.asarray(reading.gyro_rad_s, dtype=float)
        if gyro.size >= 3 and abs(gyro[2]) <= self.noise.max_plausible_yaw_rate_rad_s \
                and 'gyro_z' not in off:
            groups.append(('gyro', [float(gyro[2])], [4], [_W]))
        return groups

    def _fuse(self, z, rows, cols):
        H = np.zeros((len(cols), 5))
        H[np.arange(len(cols)), cols] = 1.0
        R = np.diag(self._r_std[rows] ** 2)
        heading_rows = [k for k, c in enumerate(cols) if c == _TH]

        def residual(a, b):
            r = a - b
            for k in heading_rows:
                r[k] = float(ref_wrap_angle(r[k]))
            return r

        ekf = self.ekf
        x_prior, P_prior = ekf.x.copy(), ekf.P.copy()
        ekf.dim_z = len(cols)
        ekf.update(z, lambda s: H, lambda s: H @ s, R=R, residual=residual)
        if not (np.all(np.isfinite(ekf.x)) and np.all(np.isfinite(ekf.P))):
            ekf.x, ekf.P = x_prior, P_prior
            return
        ekf.x[_TH] = float(ref_wrap_angle(ekf.x[_TH]))


# ------------------------------------------------------------------------ comparison
class Agreement:
    """Largest relative disagreement seen (x, P) over a run."""

    def __init__(self):
        self.x = 0.0
        self.P = 0.0
        self.steps = 0

    def check(self, new: PoseEstimate, ref: PoseEstimate, where: str) -> None:
        assert new.used == ref.used and new.rejected == ref.rejected, \
            (where, new.used, ref.used, new.rejected, ref.rejected)
        assert new.stamp_s == ref.stamp_s or (math.isnan(new.stamp_s)
                                              and math.isnan(ref.stamp_s)), where
        P_ref, P_new = ref.covariance, new.covariance
        sig = np.sqrt(np.diag(P_ref))
        xr = np.array([ref.x_m, ref.y_m, ref.theta_rad, ref.v_m_s, ref.omega_rad_s])
        xn = np.array([new.x_m, new.y_m, new.theta_rad, new.v_m_s, new.omega_rad_s])
        dx = xn - xr
        dx[_TH] = float(ref_wrap_angle(dx[_TH]))
        ex = float(np.max(np.abs(dx) / np.maximum(np.abs(xr), sig)))
        eP = float(np.max(np.abs(P_new - P_ref) / np.outer(sig, sig)))
        self.x, self.P = max(self.x, ex), max(self.P, eP)
        self.steps += 1
        assert ex <= RTOL and eP <= RTOL, (where, ex, eP, xn, xr)


def closed_loop(sim, lc, n_steps, hook=None):
    """Drive lc on sim; a ReferenceEstimator follows lc.estimator reading by reading."""
    ref, agree, headings, reached = None, Agreement(), [], 0
    for k in range(n_steps):
        if hook is not None:
            hook(k, lc, ref)
        reading, t = sim.sensors(), sim.t_s
        had_estimator = lc.estimator is not None
        cmd, status = lc.step(reading, t)
        if lc.estimator is not None:
            if not had_estimator:
                # The LC made its estimator from this reading and updated it with it too.
                fresh = PoseEstimator.from_first_reading(reading, lc.noise, lc.geometry)
                ref = ReferenceEstimator.like(fresh)
                ref.set_excluded_channels(lc.estimator.excluded_channels)
            stamp = reading.stamp_s if math.isfinite(reading.stamp_s) else t
            # LocomotionController.step updates its estimator unless the reading is stale.
            if t - stamp <= lc.params.stale_timeout_s:
                ref_pose = ref.update(reading, stamp)
                agree.check(lc.estimator.estimate(), ref_pose, f'step {k}, t {t:.2f} s')
        headings.append(sim.truth().theta_rad)
        reached += len(status.events)
        sim.step(cmd, DT_S)
    return agree, np.unwrap(headings), reached


def scaled_reference_plan(scale=1.0 / 20.0):
    """The reference tour (shortest order), positions scaled: sharp turns within seconds."""
    m = load_reference_mission()
    _length, order = shortest_open_tour(m)
    return [PlanWaypoint(w.id, w.x_m * scale, w.y_m * scale, w.speed_m_s, w.reward)
            for w in plan_from_mission(m, order, m.cruise_speed_m_s)]


# ----------------------------------------------------------------------------- tests
def test_closed_loop_reference_tour_matches_filterpy_step_by_step():
    """3000 steps (150 s) of the reference tour at 1:20 scale: the drive to w1, its
    arrival and the turn (about 55 deg) towards w4; new and reference agree at every step."""
    p = RoverParameters.default()
    sim = Simulator(p, seed=1, sensor_rate_hz=20.0)
    lc = LocomotionController.from_rover_parameters(p)
    assert lc.set_plan(scaled_reference_plan()) == (True, '')
    agree, headings, reached = closed_loop(sim, lc, N_STEPS)
    assert agree.steps == N_STEPS
    assert reached >= 1, reached
    assert np.ptp(headings) > math.radians(45.0), np.degrees(np.ptp(headings))   # a turn
    assert agree.x <= RTOL and agree.P <= RTOL
    print(f'max relative disagreement over {agree.steps} steps: x {agree.x:.2e}, '
          f'P {agree.P:.2e}')


def test_closed_loop_with_sensor_faults_matches_filterpy():
    """Gate rejections (GPS and magnetometer bias jumps), a wheel dropout, channels
    excluded and given back: the safety paths agree too."""
    p = RoverParameters.default()
    sim = Simulator(p, seed=3, sensor_rate_hz=20.0)
    lat_bias = math.degrees(60.0 / p.earth_radius_m)          # a 60 m jump north
    sim.inject(FaultInjection.checked('sensor_bias:gps_latitude', lat_bias, onset_time_s=30.0))
    sim.inject(FaultInjection.checked('sensor_bias:mag_x', 25.0, onset_time_s=45.0))
    sim.inject(FaultInjection.checked('sensor_dropout:wheel_speed_BL', onset_time_s=20.0))
    lc = LocomotionController.from_rover_parameters(p)
    assert lc.set_plan(scaled_reference_plan()) == (True, '')
    rejected = set()

    def hook(k, lc_, ref):
        if ref is not None and ref.rejected:
            rejected.update(ref.rejected)
        if k == 1400:             # diagnosed: stop using the faulty channels
            assert lc_.set_faulty_sensors({'gps_latitude', 'mag_x'}) == (True, '')
            ref.set_excluded_channels({'gps_latitude', 'mag_x'})
        if k == 2200:
            assert lc_.set_faulty_sensors({'gyro_z', 'wheel_speed_FR'}) == (True, '')
            ref.set_excluded_channels({'gyro_z', 'wheel_speed_FR'})
    agree, _headings, _reached = closed_loop(sim, lc, N_STEPS, hook)
    assert agree.steps == N_STEPS
    assert rejected == {'gps', 'mag'}, rejected
    print(f'max relative disagreement over {agree.steps} steps: x {agree.x:.2e}, '
          f'P {agree.P:.2e}')


@pytest.mark.filterwarnings('ignore:overflow encountered', 'ignore:invalid value encountered')
@pytest.mark.parametrize('gate, repeated', [(5.0, False), (None, True), (2.0, False)])
def test_perturbed_readings_match_filterpy(gate, repeated):
    """Open loop over simulator readings with NaN channels, implausible wheel and gyro
    values, zero magnetometer, NaN / repeated / absurd stamps: same state, same channels."""
    p = RoverParameters.default()
    geo = SensorGeometry.from_rover_parameters(p)
    noise = EstimatorNoise()
    sim = Simulator(p, seed=5, sensor_rate_hz=20.0)
    rng = np.random.default_rng(7)
    est = PoseEstimator([0.0, 0.0, 0.3, 0.0, 0.0], np.diag([4.0, 4.0, 0.05, 0.01, 0.01]),
                        noise, geo, t0_s=0.0, fuse_repeated_gps=repeated,
                        innovation_gate_sigma=gate)
    ref = ReferenceEstimator.like(est)
    agree, rejected, used = Agreement(), set(), set()
    cmd = np.array([2.0, 3.5, 2.0, 3.5])
    for k in range(1500):
        r = sim.sensors().copy()
        t = sim.t_s
        u = rng.random(10)
        if u[0] < 0.05:
            r.gps_latitude_deg = math.nan
        if u[1] < 0.05:
            r.mag_ut[rng.integers(0, 2)] = math.nan
        if u[2] < 0.02:
            r.mag_ut[:2] = 0.0
        if u[3] < 0.1:
            r.wheel_speed_rad_s[rng.integers(0, 4)] = rng.choice([math.nan, 1e300, -500.0])
        if u[4] < 0.03:
            r.wheel_speed_rad_s[:] = math.nan
        if u[5] < 0.05:
            r.gyro_rad_s[2] = rng.choice([math.nan, 40.0, -1e9])
        if u[6] < 0.05:
            r.stamp_s = math.nan                  # the t_s argument is used instead
        elif u[6] < 0.08:
            r.stamp_s = t - 0.5                   # older than the last: no predict
        if u[7] < 0.03:
            r.gps_latitude_deg += math.degrees(200.0 / p.earth_radius_m)   # outlier
        if k == 700:
            for e in (est, ref):
                e.set_excluded_channels({'mag_y', 'wheel_speed_FL'})
        if k == 1000:
            for e in (est, ref):
                e.set_excluded_channels(())
        pose = est.update(r, t)
        agree.check(pose, ref.update(r, t), f'step {k}')
        rejected.update(pose.rejected)
        used.update(pose.used)
        if k == 1200:                               # absurd time jump: the prior is kept
            for e in (est, ref):
                e.predict(1e308)
            agree.check(est.estimate(), ref.estimate(), 'after the time jump')
            assert est.t_s == 1e308 and np.all(np.isfinite(est.estimate().covariance))
        if k % 200 == 0:
            cmd = cmd[[1, 0, 3, 2]]                 # alternate turns
        sim.step(cmd, DT_S)
    assert used == {'gps', 'mag', 'odometry', 'gyro'}
    assert ('gps' in rejected) == (gate is not None), rejected
    print(f'max relative disagreement over {agree.steps} steps: x {agree.x:.2e}, '
          f'P {agree.P:.2e}')
