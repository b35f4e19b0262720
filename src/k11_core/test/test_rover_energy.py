"""Energy balance: battery energy out = every loss + stored kinetic/magnetic energy."""
import numpy as np
import pytest

from k11_core.faults import FaultInjection
from k11_core.rover import Simulator


def _check(led, tol=0.01):
    sinks = sum(v for k, v in led.items() if k not in ('battery_out', 'residual'))
    assert led['battery_out'] > 0
    assert abs(led['battery_out'] - sinks) / led['battery_out'] < tol
    assert led['residual'] == pytest.approx(led['battery_out'] - sinks)


def test_energy_balance_straight_run():
    sim = Simulator(seed=0)
    sim.run([2.5] * 4, 600.0)
    led = sim.energy_ledger()
    _check(led)
    for k in ('copper_loss', 'controller_loss', 'axle_friction', 'rolling'):
        assert led[k] > 0
    assert led['parasitic'] == 0.0
    # steady straight driving: almost no slip
    assert led['slip'] < 1e-3 * led['battery_out']


def test_energy_balance_mixed_drive_with_faults():
    sim = Simulator(seed=0)
    sim.inject(FaultInjection.checked('parasitic_load', 0.3, 20.0))
    sim.inject(FaultInjection.checked('motor_friction:BL', 10.0, 40.0))
    sim.inject(FaultInjection.checked('parasitic_resistance', 50.0, 60.0))
    rng = np.random.default_rng(4)
    for k in range(4000):
        if k % 100 == 0:
            cmd = rng.uniform(-4, 6, size=4)
        sim.step(cmd, 0.05)
    led = sim.energy_ledger()
    _check(led)
    assert led['parasitic'] > 0 and led['slip'] > 0 and led['rotational_friction'] > 0
    # mechanical energy delivered by the motors equals the wheel-side sinks
    assert abs(led['residual']) < 1e-3 * led['battery_out']


def test_energy_balance_regeneration_and_stop():
    sim = Simulator(seed=0)
    sim.run([6.0] * 4, 30.0)
    sim.run([0.0] * 4, 30.0)           # braking through the controllers
    led = sim.energy_ledger()
    _check(led)
    assert abs(sim.truth().v_m_s) < 1e-3
