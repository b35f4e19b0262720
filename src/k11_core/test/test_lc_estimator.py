"""PoseEstimator on synthetic readings built from known poses with the paper's sensor
equations (29-30 GPS, 37 gyro, 38-40 magnetometer) and seeded noise."""
import math

import numpy as np
import pytest

from k11_core.lc.estimator import (
    DEFAULT_P0,
    EstimatorNoise,
    PoseEstimator,
    SensorGeometry,
    gps_to_local,
    local_to_gps,
    magnetometer_heading,
    measured_pose,
    odometry_speed,
    wrap_angle,
)
from k11_core.types import SensorReading

GEO = SensorGeometry(wheel_radius_m=0.15, gps_origin_lat_deg=37.41, gps_origin_lon_deg=-122.06,
                     earth_radius_m=6_371_000.0, mag_declination_rad=math.radians(13.5))
MAG_M_UT, MAG_INCL_RAD = 48.0, math.radians(61.0)
START_ERROR = (4.0, -3.0, math.radians(15.0))   # x m, y m, heading rad


def synthetic_reading(t_s, x, y, th, v, omega, rng, gps_std=2.5, mag_std_ut=0.6,
                      wheel_std=0.05, gyro_std=0.005):
    lat = GEO.gps_origin_lat_deg + math.degrees(math.atan(y / GEO.earth_radius_m))  # eq 29
    lon = GEO.gps_origin_lon_deg + math.degrees(math.atan(x / GEO.earth_radius_m))  # eq 30
    lat += math.degrees(rng.normal(0.0, gps_std) / GEO.earth_radius_m)
    lon += math.degrees(rng.normal(0.0, gps_std) / GEO.earth_radius_m)
    th_d = GEO.mag_declination_rad
    mag = np.array([MAG_M_UT * math.sin(th + th_d) * math.cos(MAG_INCL_RAD),   # eq 38
                    MAG_M_UT * math.cos(th + th_d) * math.cos(MAG_INCL_RAD),   # eq 39
                    MAG_M_UT * math.sin(MAG_INCL_RAD)])                        # eq 40
    mag = mag + rng.normal(0.0, mag_std_ut, 3)
    wheel = np.full(4, v / GEO.wheel_radius_m)
    # Skid steer: left wheels slower when turning left (omega > 0), track 1 m.
    wheel[[0, 2]] -= 0.5 * omega / GEO.wheel_radius_m
    wheel[[1, 3]] += 0.5 * omega / GEO.wheel_radius_m
    wheel = wheel + rng.normal(0.0, wheel_std, 4)
    gyro = np.array([0.0, 0.0, omega]) + rng.normal(0.0, gyro_std, 3)
    return SensorReading(stamp_s=t_s, gps_latitude_deg=lat, gps_longitude_deg=lon,
                         gps_altitude_m=10.0, gyro_rad_s=gyro, mag_ut=mag,
                         wheel_speed_rad_s=wheel)


def trajectory(duration_s=300.0, rate_hz=20.0, speed=0.5, start_heading=2.5):
    """Known poses: straight, left turn through +-pi, straight, right turn, straight."""
    dt = 1.0 / rate_hz
    n = int(duration_s * rate_hz)
    t = np.arange(n) * dt
    omega = np.zeros(n)
    omega[(t > 40) & (t < 80)] = 0.05
    omega[(t > 150) & (t < 190)] = -0.08
    x = np.zeros(n)
    y = np.zeros(n)
    th = np.zeros(n)
    th[0] = start_heading
    for k in range(1, n):
        th[k] = th[k - 1] + omega[k - 1] * dt
        x[k] = x[k - 1] + speed * math.cos(th[k - 1] + 0.5 * omega[k - 1] * dt) * dt
        y[k] = y[k - 1] + speed * math.sin(th[k - 1] + 0.5 * omega[k - 1] * dt) * dt
    return t, x, y, wrap_angle(th), np.full(n, speed), omega


def run_filter(seed, drop_gps=None, start_error=START_ERROR,
               gps_hold_samples=1, mag_y_bias=None, gate=5.0):
    rng = np.random.default_rng(seed)
    t, x, y, th, v, w = trajectory()
    x0 = [x[0] + start_error[0], y[0] + start_error[1], th[0] + start_error[2], 0.0, 0.0]
    est = PoseEstimator(x0, np.diag([25.0, 25.0, 0.1, 0.25, 0.01]), EstimatorNoise(), GEO,
                        t0_s=t[0], innovation_gate_sigma=gate)
    pos_err, head_err, used = [], [], []
    held = None
    for k in range(len(t)):
        r = synthetic_reading(t[k], x[k], y[k], th[k], v[k], w[k], rng)
        if k % gps_hold_samples == 0:
            held = (r.gps_latitude_deg, r.gps_longitude_deg)
        r.gps_latitude_deg, r.gps_longitude_deg = held   # a 1 Hz receiver repeats its fix
        if mag_y_bias is not None and t[k] >= mag_y_bias[0]:
            r.mag_ut = r.mag_ut + np.array([0.0, mag_y_bias[1], 0.0])   # sensor_bias:mag_y
        if drop_gps is not None and drop_gps[0] <= t[k] < drop_gps[1]:
            r.gps_latitude_deg = math.nan
            r.gps_longitude_deg = math.nan
        e = est.update(r)
        pos_err.append(math.hypot(e.x_m - x[k], e.y_m - y[k]))
        head_err.append(abs(float(wrap_angle(e.theta_rad - th[k]))))
        used.append(e.used)
        assert np.all(np.isfinite(e.covariance)) and math.isfinite(e.x_m)
        assert -math.pi <= e.theta_rad < math.pi
    return t, np.array(pos_err), np.degrees(head_err), used


def test_gps_inversion_round_trip():
    for x, y in [(0.0, 0.0), (1234.5, -678.9), (-4000.0, 2500.0)]:
        lat, lon = local_to_gps(x, y, GEO)
        xb, yb = gps_to_local(lat, lon, GEO)
        assert xb == pytest.approx(x, abs=1e-6) and yb == pytest.approx(y, abs=1e-6)
    lat, lon = local_to_gps(0.0, 100.0, GEO)
    assert lat > GEO.gps_origin_lat_deg and lon == GEO.gps_origin_lon_deg  # north = latitude


@pytest.mark.parametrize('heading', [-3.0, -1.2, 0.0, 0.4, math.pi / 2, 3.1])
def test_magnetometer_inversion_matches_eqs_38_39(heading):
    th_d = GEO.mag_declination_rad
    m_x = MAG_M_UT * math.sin(heading + th_d) * math.cos(MAG_INCL_RAD)
    m_y = MAG_M_UT * math.cos(heading + th_d) * math.cos(MAG_INCL_RAD)
    got = magnetometer_heading(m_x, m_y, GEO)
    assert abs(float(wrap_angle(got - heading))) < 1e-12


def test_odometry_speed_uses_side_means_and_tolerates_one_missing_wheel():
    assert odometry_speed([2.0, 4.0, 2.0, 4.0], 0.15) == pytest.approx(0.15 * 3.0)
    assert odometry_speed([2.0, 4.0, math.nan, 4.0], 0.15) == pytest.approx(0.15 * 3.0)
    assert math.isnan(odometry_speed([math.nan, 4.0, math.nan, 4.0], 0.15))


def test_filter_converges_from_wrong_start_and_tracks_through_turns():
    t, pos, head, _ = run_filter(seed=11)
    settled = t > 30.0
    # GPS noise is 2.5 m per axis; the fused estimate must do much better.
    assert np.median(pos[settled]) < 0.5, np.median(pos[settled])
    assert np.max(pos[settled]) < 1.0, np.max(pos[settled])
    assert np.median(head[settled]) < 1.0 and np.max(head[settled]) < 2.0, \
        (np.median(head[settled]), np.max(head[settled]))
    assert pos[0] > 3.0  # it really started off


def test_nan_gps_is_skipped_and_dead_reckoning_keeps_the_estimate():
    t, pos, head, used = run_filter(seed=5, drop_gps=(100.0, 130.0))
    gap = (t >= 100.0) & (t < 130.0)
    assert all('gps' not in u for u, g in zip(used, gap) if g)
    assert all('gps' in u for u, g in zip(used, gap) if not g)
    assert np.max(pos[gap]) < 3.0
    assert np.max(pos[t > 160.0]) < 2.0


def test_all_nan_reading_only_predicts_and_update_does_not_mutate_input():
    rng = np.random.default_rng(3)
    est = PoseEstimator([0.0, 0.0, 0.0, 0.5, 0.0], DEFAULT_P0, EstimatorNoise(), GEO, t0_s=0.0)
    empty = SensorReading(stamp_s=1.0)
    before = empty.copy()
    e = est.update(empty)
    assert e.used == () and e.x_m == pytest.approx(0.5) and e.stamp_s == 1.0
    assert np.trace(e.covariance) > np.trace(DEFAULT_P0)
    r = synthetic_reading(1.05, 0.5, 0.0, 0.0, 0.5, 0.0, rng)
    copy = r.copy()
    est.update(r)
    for name in ('gyro_rad_s', 'mag_ut', 'wheel_speed_rad_s'):
        assert np.array_equal(getattr(r, name), getattr(copy, name))
    assert r.gps_latitude_deg == copy.gps_latitude_deg
    assert np.isnan(empty.gps_latitude_deg) and np.all(np.isnan(before.mag_ut))


def test_bad_constructor_input_is_rejected_with_reason():
    with pytest.raises(ValueError, match='x0'):
        PoseEstimator([0.0, math.nan, 0, 0, 0], DEFAULT_P0, EstimatorNoise(), GEO)
    with pytest.raises(ValueError, match='P0'):
        PoseEstimator([0.0] * 5, -np.eye(5), EstimatorNoise(), GEO)
    with pytest.raises(ValueError, match='wheel_radius_m'):
        SensorGeometry(wheel_radius_m=math.nan, gps_origin_lat_deg=0.0, gps_origin_lon_deg=0.0)


def test_from_first_reading_needs_gps_and_magnetometer():
    rng = np.random.default_rng(8)
    r = synthetic_reading(0.0, 10.0, -5.0, 1.0, 0.0, 0.0, rng, gps_std=0.0, mag_std_ut=0.0)
    assert measured_pose(r, GEO) == pytest.approx((10.0, -5.0, 1.0), abs=1e-6)
    est = PoseEstimator.from_first_reading(r, EstimatorNoise(), GEO)
    assert est.estimate().x_m == pytest.approx(10.0, abs=1e-6)
    no_gps = r.with_channel('gps_latitude', math.nan)
    assert PoseEstimator.from_first_reading(no_gps, EstimatorNoise(), GEO) is None


def test_held_gps_fix_is_fused_once_and_1hz_gps_still_converges():
    t, pos, head, used = run_filter(seed=21, gps_hold_samples=20)
    gps_steps = [k for k, u in enumerate(used) if 'gps' in u]
    assert gps_steps == list(range(0, len(t), 20))
    settled = t > 30.0
    assert np.median(pos[settled]) < 1.0 and np.max(pos[settled]) < 2.0, \
        (np.median(pos[settled]), np.max(pos[settled]))
    assert np.max(head[settled]) < 2.0


def test_innovation_gate_rejects_a_gps_outlier():
    rng = np.random.default_rng(9)
    est = PoseEstimator([0.0, 0.0, 0.0, 0.5, 0.0], np.diag([0.25, 0.25, 1e-4, 1e-3, 1e-4]),
                        EstimatorNoise(), GEO, t0_s=0.0)
    r = synthetic_reading(0.05, 0.025 + 40.0, 0.0, 0.0, 0.5, 0.0, rng, gps_std=0.0)  # 40 m off
    e = est.update(r)
    assert e.rejected == ('gps',) and 'gps' not in e.used and abs(e.x_m - 0.025) < 0.1
    ungated = PoseEstimator([0.0, 0.0, 0.0, 0.5, 0.0], np.diag([0.25, 0.25, 1e-4, 1e-3, 1e-4]),
                            EstimatorNoise(), GEO, t0_s=0.0, innovation_gate_sigma=None)
    assert ungated.update(r).x_m > 1.0                      # the same reading would drag it
    with pytest.raises(ValueError, match='innovation_gate_sigma'):
        PoseEstimator([0.0] * 5, DEFAULT_P0, EstimatorNoise(), GEO, innovation_gate_sigma=-1.0)


def test_abrupt_magnetometer_bias_is_gated_out_and_the_gyro_carries_the_heading():
    # +12 uT on m_y (horizontal field 23 uT) turns the measured heading by up to ~30 deg,
    # depending on the heading; where the shift is small the reading passes the gate, so the
    # error is bounded by about the gate width. (A slowly drifting or stuck sensor passes any
    # gate; isolating it is the diagnoser's job.)
    t, pos, head, used = run_filter(seed=13, mag_y_bias=(100.0, 12.0))
    t_u, pos_u, head_u, _ = run_filter(seed=13, mag_y_bias=(100.0, 12.0), gate=None)
    after = t > 100.0
    assert np.median(head_u[after]) > 15.0           # without the gate the bias wins
    assert np.max(head[after]) < 8.0, np.max(head[after])
    assert np.median(head[after]) < 2.0
    assert np.max(pos[after]) < 1.5
    accepted = sum('mag' in u for u, a in zip(used, after) if a)
    assert accepted < 0.05 * after.sum()


def test_excluded_channels_are_not_used():
    rng = np.random.default_rng(17)
    est = PoseEstimator([0.0, 0.0, 0.0, 0.5, 0.0], DEFAULT_P0, EstimatorNoise(), GEO, t0_s=0.0,
                        excluded_channels={'gps_latitude', 'wheel_speed_BL'})
    r = synthetic_reading(0.05, 0.025, 0.0, 0.0, 0.5, 0.0, rng)
    r.wheel_speed_rad_s = np.array([3.0, 3.0, 100.0, 3.0])     # BL reading is garbage
    e = est.update(r)
    assert 'gps' not in e.used and {'mag', 'odometry', 'gyro'} <= set(e.used)
    assert e.v_m_s < 0.6                                      # the garbage wheel was ignored
    est.set_excluded_channels(['mag_y', 'gyro_z'])
    e = est.update(synthetic_reading(0.10, 0.05, 0.0, 0.0, 0.5, 0.0, rng))
    assert set(e.used) == {'gps', 'odometry'}
    with pytest.raises(ValueError, match='cell_voltage_01'):
        est.set_excluded_channels({'cell_voltage_01'})
    assert est.excluded_channels == {'mag_y', 'gyro_z'}
