"""The calibrated defaults reproduce the README's calibration table (coarse steps)."""
import math

import pytest

from k11_core.rover import RoverParameters
from k11_core.rover.calibration import TARGET_BY_KEY, evaluate


@pytest.fixture(scope='module')
def figures():
    return evaluate(RoverParameters.default(), H=1.0, h=0.25)


def _err(fig, key):
    return fig[key] / TARGET_BY_KEY[key].value - 1.0


@pytest.mark.parametrize('key,tol', [('nominal_eod_s', 0.02), ('parasitic_eod_s', 0.02),
                                     ('prop_ot_05_s', 0.02), ('prop_ot_04_s', 0.02),
                                     ('robust_eod_04_s', 0.05)])
def test_met_figures(figures, key, tol):
    assert abs(_err(figures, key)) < tol


def test_never_figures(figures):
    assert math.isinf(figures['prop_ot_03_s']) and figures['prop_max_td_03_degc'] < 68.0
    assert math.isinf(figures['robust_ot_any_s'])


@pytest.mark.parametrize('key', ['prop_eod_03_s', 'robust_eod_05_s', 'robust_eod_03_s'])
def test_documented_misses_do_not_grow(figures, key):
    # README: these cannot be met together with rows 1-2 by a plausible motor (k_tau >= 1.2)
    assert abs(_err(figures, key)) < 0.17


def test_ranges(figures):
    assert figures['nominal_range_km'] == pytest.approx(8.2, rel=0.03)
    assert figures['parasitic_range_km'] == pytest.approx(6.9, rel=0.03)
    assert figures['nominal_bus_current_a'] < 0.7
