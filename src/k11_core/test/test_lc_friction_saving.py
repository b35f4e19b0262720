"""Paper §6.2 on the simulator: under a back-left friction fault the friction-robust
(differential-speed) controller holds the same mean speed with less total current
than the proportional controller."""
import numpy as np
import pytest

from k11_core.faults import FaultInjection
from k11_core.lc import differential_speed_command, friction_coefficients, proportional_command
from k11_core.rover import AxleFriction, RoverParameters, Simulator

DT_S = 0.05
CRUISE_M_S = 0.5


def drive_straight(command, duration_s=400.0, settle_s=200.0):
    """Hold a straight-line command on a rover with BL friction x10; return
    (mean bus current A, mean forward speed m/s) over the settled part."""
    p = RoverParameters.default()
    sim = Simulator(p, seed=5, initial_soc=p.nominal_initial_soc)
    sim.inject(FaultInjection.checked('motor_friction:BL', 10.0, onset_time_s=0.0))
    currents, speeds = [], []
    while sim.t_s < duration_s:
        sim.step(command, DT_S)
        if sim.t_s >= settle_s:
            truth = sim.truth()
            currents.append(truth.bus_current_a)
            speeds.append(truth.v_m_s)
    return float(np.mean(currents)), float(np.mean(speeds))


def test_robust_controller_draws_less_current_at_the_same_mean_speed():
    p = RoverParameters.default()
    limit = p.max_wheel_speed_rad_s
    proportional = proportional_command(0.0, CRUISE_M_S, 0.3, p.wheel_radius_m, limit)
    mu = friction_coefficients(AxleFriction.from_rover_parameters(p), {'BL': 10.0},
                               CRUISE_M_S / p.wheel_radius_m)
    robust = differential_speed_command(0.0, CRUISE_M_S, 0.3, p.wheel_radius_m, limit, mu)
    # Eqs. 56-57: each side's mean command is unchanged.
    assert robust[0] + robust[2] == pytest.approx(proportional[0] + proportional[2])
    i_prop, v_prop = drive_straight(proportional)
    i_robust, v_robust = drive_straight(robust)
    saving = 1.0 - i_robust / i_prop
    print(f'\nBL friction x10 at {CRUISE_M_S} m/s: proportional {i_prop:.3f} A at '
          f'{v_prop:.3f} m/s, robust {i_robust:.3f} A at {v_robust:.3f} m/s: '
          f'{100 * saving:.1f} % less current')
    assert v_robust == pytest.approx(v_prop, rel=0.03), 'same mean speed'
    assert saving > 0.05, f'robust controller saves only {100 * saving:.1f} %'
