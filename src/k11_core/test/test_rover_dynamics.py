"""Body, wheels, motors: closed-form steady states, turning, pose, sensors, numerics."""
import math

import numpy as np
import pytest

from k11_core.rover import RoverModel, RoverParameters, Simulator, straight_command
from k11_core.rover import layout as LY


def _steady(sim, cmd, t=30.0):
    sim.run(cmd, t)
    return sim.truth()


def test_pi_straight_run_reaches_command_and_closed_form_current():
    p = RoverParameters.default()
    sim = Simulator(p, seed=3)
    u = 0.5 / p.wheel_radius_m
    tr = _steady(sim, [u] * 4)
    # integral action: wheel speed = command, body speed = r_w * u (no slip when all equal)
    np.testing.assert_allclose(tr.wheel_speed_rad_s, u, rtol=1e-6)
    assert tr.v_m_s == pytest.approx(p.wheel_radius_m * u, rel=1e-6)
    assert tr.omega_rad_s == pytest.approx(0.0, abs=1e-9)
    # eqs. 3-6 at steady state: k_tau i = tau_f0 + tau_rr0 + (mu_f + k_rr) omega
    sgn = u / math.hypot(u, p.coulomb_smoothing_rad_s)
    torque = (p.axle_static_friction_nm + p.rolling_static_torque_nm) * sgn \
        + (p.axle_viscous_friction_nms + p.rolling_viscous_nms) * u
    i = torque / p.motor_torque_constant_nm_a
    np.testing.assert_allclose(tr.winding_current_a, i, rtol=1e-6)
    # eq. 10 at steady state and eq. 11 (physical form) + controller logic supply
    v = p.motor_back_emf_v_s_rad * u + p.motor_resistance_ohm * i
    np.testing.assert_allclose(tr.motor_voltage_v, v, rtol=1e-6)
    ibw = (v * i / p.controller_efficiency + p.controller_quiescent_power_w) / tr.bus_voltage_v
    np.testing.assert_allclose(tr.battery_side_current_a, ibw, rtol=1e-4)
    assert tr.bus_current_a == pytest.approx(tr.battery_side_current_a.sum(), rel=1e-9)
    assert tr.string_current_a.sum() == pytest.approx(tr.bus_current_a, rel=1e-9)


def test_p_only_steady_wheel_speed_closed_form():
    p = RoverParameters.default().with_overrides({'pid_i_v_rad': 0.0, 'pid_p_v_s_rad': 6.0})
    sim = Simulator(p, seed=3)
    u = 3.0
    tr = _steady(sim, [u] * 4, 40.0)
    k, kw, R, P = (p.motor_torque_constant_nm_a, p.motor_back_emf_v_s_rad,
                   p.motor_resistance_ohm, p.pid_p_v_s_rad)
    t0 = p.axle_static_friction_nm + p.rolling_static_torque_nm
    c = p.axle_viscous_friction_nms + p.rolling_viscous_nms
    # k (P (u - w) - kw w) / R = t0 + c w
    w = (k * P * u / R - t0) / (k * (P + kw) / R + c)
    np.testing.assert_allclose(tr.wheel_speed_rad_s, w, rtol=1e-4)
    assert w < u


def test_turn_in_place_ccw_closed_form_rate():
    p = RoverParameters.default()
    sim = Simulator(p, seed=3)
    a = 2.0
    tr = _steady(sim, [-a, a, -a, a], 40.0)        # left back, right forward
    assert tr.v_m_s == pytest.approx(0.0, abs=1e-9)
    assert tr.omega_rad_s > 0.0                    # CCW (ENU)
    d = p.half_diagonal_m
    cd = d * math.cos(p.gamma_rad)                 # = b / 2
    # J dw/dt = d cos(g) mu_s r sum(-side * w_w) - 4 d^2 mu_gr w = 0
    om = (cd * p.slip_friction_n_s_m * p.wheel_radius_m * 4 * a
          / (4 * d * d * p.rotational_friction_n_s_m))
    assert tr.omega_rad_s == pytest.approx(om, rel=1e-4)
    # below the kinematic skid-steer rate r a / (b / 2)
    assert tr.omega_rad_s < p.wheel_radius_m * a / cd
    # heading grows, position stays
    assert abs(tr.x_m) < 1e-6 and abs(tr.y_m) < 1e-6
    sim2 = Simulator(p, seed=3)
    tr2 = _steady(sim2, [a, -a, a, -a], 40.0)
    assert tr2.omega_rad_s == pytest.approx(-tr.omega_rad_s, rel=1e-9)


def test_pose_and_gps_straight_east_then_north():
    p = RoverParameters.default()
    model = RoverModel(p)
    x = model.initialize(0.6)
    u = straight_command(p, 0.5)
    for _ in range(200):
        x = model.next_state(x, u, 0.05)
    assert x[LY.S_X] > 3.0 and abs(x[LY.S_Y]) < 1e-9
    s = model.ideal_sensors(x)
    assert s[LY.C_LON] > p.gps_origin_lon_deg                       # eq. 30: east -> longitude
    assert s[LY.C_LAT] == pytest.approx(p.gps_origin_lat_deg)       # eq. 29
    assert s[LY.C_LON] - p.gps_origin_lon_deg == pytest.approx(
        math.degrees(math.atan(x[LY.S_X] / p.earth_radius_m)))
    x2 = model.initialize(0.6, pose=(0.0, 0.0, math.pi / 2))
    for _ in range(200):
        x2 = model.next_state(x2, u, 0.05)
    assert x2[LY.S_Y] > 3.0 and abs(x2[LY.S_X]) < 1e-6
    s2 = model.ideal_sensors(x2)
    assert s2[LY.C_LAT] > p.gps_origin_lat_deg


def test_sensor_equations_32_to_40():
    p = RoverParameters.default()
    model = RoverModel(p)
    x = model.initialize(0.6, pose=(0.0, 0.0, 0.7))
    x[LY.S_VDOT], x[LY.S_OMDOT], x[LY.S_OM] = 0.3, -0.2, 0.05
    s = model.ideal_sensors(x)
    th, hl = 0.7, p.rover_length_m / 2
    assert s[LY.C_ACC] == pytest.approx(0.3 * math.cos(th) - 0.2 * hl * math.cos(th + math.pi / 2))
    assert s[LY.C_ACC + 1] == pytest.approx(0.3 * math.sin(th)
                                            - 0.2 * hl * math.sin(th + math.pi / 2))
    assert s[LY.C_ACC + 2] == pytest.approx(9.81)
    assert list(s[LY.C_GYRO:LY.C_GYRO + 3]) == pytest.approx([0.0, 0.0, 0.05])
    M, td, ti = p.mag_field_ut, p.mag_declination_rad, p.mag_inclination_rad
    assert s[LY.C_MAG] == pytest.approx(M * math.sin(th + td) * math.cos(ti))
    assert s[LY.C_MAG + 1] == pytest.approx(M * math.cos(th + td) * math.cos(ti))
    assert s[LY.C_MAG + 2] == pytest.approx(M * math.sin(ti))


def test_next_state_is_pure_and_resumable():
    p = RoverParameters.default()
    model = RoverModel(p)
    x0 = model.initialize(0.5)
    x0_copy = x0.copy()
    rng = np.random.default_rng(0)
    cmds = rng.uniform(-3, 4, size=(40, 4))
    xa = x0
    for c in cmds:
        xa = model.next_state(xa, c, 0.05)
    np.testing.assert_array_equal(x0, x0_copy)
    # resuming from a saved state gives bit-identical results
    xb = x0
    for c in cmds[:17]:
        xb = model.next_state(xb, c, 0.05)
    saved = xb.copy()
    model2 = RoverModel(p)
    for c in cmds[17:]:
        saved = model2.next_state(saved, c, 0.05)
    np.testing.assert_array_equal(saved, xa)


def test_default_steps_match_fine_reference():
    """The 0.05 s / 0.01 s scheme against a 0.005 s / 0.0005 s reference."""
    p = RoverParameters.default()
    out = {}
    for H, h in ((0.05, 0.01), (0.005, 0.0005)):
        sim = Simulator(p, seed=0, initial_soc=0.1, sensor_rate_hz=1.0 / H, mech_substep_s=h)
        sim.run(straight_command(p, 0.5), 1e5, stop_on=['battery_eod'])
        out[H] = (sim.eol_events[0].t_s, sim.truth())
    (t1, a), (t2, b) = out[0.05], out[0.005]
    assert abs(t1 - t2) / t2 < 1e-3
    assert abs(a.x_m - b.x_m) / b.x_m < 1e-3


def test_voltage_saturation_limits_speed():
    p = RoverParameters.default()
    sim = Simulator(p, seed=0)
    u = p.max_wheel_speed_rad_s
    sim.run([u] * 4, 20.0)
    tr = sim.truth()
    assert np.all(np.abs(tr.motor_voltage_v) <= tr.bus_voltage_v + 1e-6)
    # commands beyond the limit are clamped and reported
    sim.step([100.0] * 4, 0.05)
    assert sim.last_command_warning
    np.testing.assert_allclose(sim.last_command, u)


def test_step_validates_dt():
    sim = Simulator(seed=0)
    with pytest.raises(ValueError):
        sim.step([0, 0, 0, 0], -1.0)
    with pytest.raises(ValueError):
        sim.step([0, 0, 0, 0], float('nan'))
    sim.step([0, 0, 0, 0], 0.0)
    assert sim.t_s == 0.0
