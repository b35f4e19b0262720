"""The CUSUM detection-delay floor beside each detection (scorecard.floor)."""
import math

import pytest

from k11_core.faults import FaultInjection, Progression
from k11_core.rover.scenario import Scenario
from k11_dx.scorecard import floor, report
from k11_dx.scorecard.metrics import Metrics


def _scenario(*faults):
    return Scenario(name='t', seed=3, initial_soc=0.57, duration_s=60.0, faults=list(faults))


def test_lorden_formula_in_samples():
    alpha = 1e-4
    n = floor.floor_samples(0.1, 0.05, alpha)
    assert n == pytest.approx(math.log(1e4) * 2 * 0.05 ** 2 / 0.1 ** 2)
    assert floor.floor_samples(10.0, 0.01, alpha) == 1.0          # never below one sample
    assert floor.floor_samples(0.0, 0.01, alpha) == math.inf
    assert floor.floor_samples(0.1, 0.0, alpha) == math.inf


def test_a_small_parasitic_load_is_seen_first_on_the_bus_current():
    # 0.03 A on a 0.02 A-noise channel: several samples, so the formula, not the
    # one-sample clamp, decides.
    f = floor.cusum_floor(_scenario(FaultInjection('parasitic_load', 0.03, 20.0)))
    assert f.channel == 'bus_current_a'
    assert f.step == pytest.approx(0.03, rel=0.05)
    assert f.sigma == pytest.approx(0.02)
    expected = floor.floor_samples(f.step, f.sigma, floor.DEFAULT_FALSE_ALARMS_PER_SAMPLE)
    assert expected > 3
    assert f.floor_s == pytest.approx(expected / 20.0)


def test_a_sensor_bias_steps_by_its_size_on_its_own_channel():
    f = floor.cusum_floor(_scenario(FaultInjection('sensor_bias:cell_voltage_05', 0.004, 20.0)))
    assert f.channel == 'cell_voltage_v[4]'
    assert f.step == pytest.approx(0.004, abs=1e-9)       # the healthy twin removes the drift


@pytest.mark.parametrize('faults, reason', [
    ((), 'nominal'),
    ((FaultInjection('parasitic_load', 0.1, 20.0, Progression.PROGRESSIVE, 0.001),), 'ramp'),
    ((FaultInjection('sensor_stuck:gyro_z', 0.0, 20.0),), 'no channel'),
])
def test_where_the_floor_does_not_apply_it_says_why(faults, reason):
    f = floor.cusum_floor(_scenario(*faults))
    assert math.isnan(f.floor_s) and reason in f.reason


def test_the_report_prints_detection_over_floor():
    fl = floor.CusumFloor(0.1, 'bus_current_a', 0.1, 0.02)
    m = Metrics('qed', 's', nominal=False, onset_s=50.0, detection_time_s=0.2)
    score = report.ScenarioScore('s', [FaultInjection('parasitic_load', 0.1, 50.0)], [m],
                                 floor=fl)
    assert score.over_floor(m) == pytest.approx(2.0)
    text = report.markdown('x', '', [score])
    assert '0.10 (bus_current_a)' in text and '2.0x' in text
    assert '0/1' in text                                   # 2.0x is over the 1.5x goal
    assert 'detection_over_floor' in report.csv_text([score]).splitlines()[0]
