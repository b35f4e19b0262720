"""Cross-check of the cell model against NASA progpy's BatteryCircuit.

progpy (==1.9.0) is a TEST-ONLY dependency. This test must not be skipped when it is
missing: the import below fails loudly.
"""
import math

import numpy as np
import pytest

try:
    from progpy.models import BatteryCircuit
except ImportError as exc:  # fail loudly, never skip
    raise ImportError('progpy==1.9.0 is required by the battery cross-check test '
                      '(test-only dependency): pip install progpy==1.9.0') from exc

from k11_core.rover import RoverParameters
from k11_core.rover.cell import simulate_cell

# Tolerances reached (README "Cross-checks"): progpy with Euler dt = 0.1 s as reference
V_TOL = 2e-3        # V, max |dv| over the discharge (both to 3.05 V)
EOD_TOL = 1e-3      # relative EOD time


_CACHE = {}


def _progpy_run(current_fn, dt):
    """progpy reference (cached: each one is computed once per test session)."""
    key = (current_fn.__name__ if hasattr(current_fn, '__name__') else current_fn, dt)
    if key not in _CACHE:
        _CACHE[key] = _progpy_run_uncached(current_fn, dt)
    return _CACHE[key]


def _constant(current):
    def fn(t):
        return current
    fn.__name__ = f'const_{current}'
    return fn


def _progpy_run_uncached(current_fn, dt):
    m = BatteryCircuit()
    res = m.simulate_to_threshold(lambda t, x=None: m.InputContainer({'i': current_fn(t)}),
                                  dt=dt, save_freq=dt, horizon=20000)
    t = np.array(res.times)
    v = np.array([o['v'] for o in res.outputs])
    return m, t, v


def _eod_interp(t, v, veod=3.0):
    k = int(np.argmax(v < veod))
    if v[k] >= veod:
        return math.nan
    return t[k - 1] + (t[k] - t[k - 1]) * (v[k - 1] - veod) / (v[k - 1] - v[k])


def test_parameters_are_progpy_defaults():
    m = BatteryCircuit()
    p = RoverParameters.default()
    pp = m.parameters
    assert pp['qMax'] == p.cell_qmax_c and pp['CMax'] == p.cell_cmax_c
    assert (pp['Cbp0'], pp['Cbp1'], pp['Cbp2'], pp['Cbp3']) == (p.cell_cb0, p.cell_cb1,
                                                               p.cell_cb2, p.cell_cb3)
    assert pp['Rs'] == p.cell_rs_ohm and pp['Cs'] == p.cell_cs_f
    assert pp['Rcp0'] == p.cell_rcp0_ohm and pp['Rcp1'] == p.cell_rcp1_ohm
    assert pp['Rcp2'] == p.cell_rcp2 and pp['Ccp'] == p.cell_ccp_f and pp['Rp'] == p.cell_rp_ohm
    assert pp['VEOD'] == p.cell_eod_voltage_v
    assert pp['Jt'] == p.cell_heat_capacity_j_k and pp['ha'] == p.cell_to_ambient_w_k
    assert pp['hcp'] == p.cell_hcp and pp['hcs'] == p.cell_hcs
    assert pp['Ta'] == pytest.approx(p.ambient_temp_degc + 273.15)


@pytest.mark.parametrize('current', [1.0, 2.0, 4.0])
@pytest.mark.parametrize('our_dt', [0.05, 1.0])
def test_constant_current(current, our_dt):
    _, tp, vp = _progpy_run(_constant(current), 0.1)
    n = int(round(tp[-1] * 1.1 / our_dt))
    ours = simulate_cell(np.full(n, current), our_dt)
    eod_p = _eod_interp(tp, vp)
    assert abs(float(ours['eod_s']) - eod_p) / eod_p < EOD_TOL
    mask = vp > 3.05
    v_ours = np.interp(tp[mask], np.concatenate([[0.0], ours['t']]),
                       np.concatenate([[vp[0]], ours['v']]))
    # skip the first 20 s: there progpy's explicit Euler (dt 0.1 s against the 1 s R_cp C_cp
    # time constant) overshoots the polarisation voltage by up to 4 mV; ours is exact
    late = tp[mask] > 20.0
    assert np.max(np.abs(v_ours[late] - vp[mask][late])) < V_TOL


def _varying(t):
    # rover-like load: a cruise level, a hill, regeneration-free stops
    base = 1.5 + 1.0 * math.sin(2.0 * math.pi * t / 900.0)
    if (t // 300) % 4 == 3:
        base *= 0.2
    return base


@pytest.mark.parametrize('our_dt', [0.05, 0.5])
def test_varying_current(our_dt):
    _, tp, vp = _progpy_run(_varying, 0.1)
    n = int(round(tp[-1] * 1.1 / our_dt))
    # progpy's Euler step uses the input at the step start; ours holds i over the step
    cur = np.array([_varying(k * our_dt) for k in range(n)])
    ours = simulate_cell(cur, our_dt)
    eod_p = _eod_interp(tp, vp)
    assert abs(float(ours['eod_s']) - eod_p) / eod_p < EOD_TOL
    mask = (vp > 3.05) & (tp > 2.0)
    v_ours = np.interp(tp[mask], ours['t'], ours['v'])
    # at the load steps the two discretisations differ for ~1 s (fastest time constant)
    err = np.abs(v_ours - vp[mask])
    assert np.percentile(err, 99) < V_TOL
    assert np.max(err) < 0.05
