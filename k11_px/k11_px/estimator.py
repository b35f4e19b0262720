"""Joint state-parameter estimation of the K11 (paper 7.2.1) with unscented Kalman
filters (filterpy), producing the ``RoverEstimate`` the predictor samples. ROS-free.

Blocks (33 small UKFs in all; each block's filters step together as one bank,
``batch_ukf``, the ``filterpy`` engine steps them one ``UnscentedKalmanFilter`` at a time
as the reference):

* 24 cells, x = (q_b, q_cp, q_cs in C, capacity factor f). Cells are separable: each has
  its own measured voltage, and a cell-local fault (capacity_fade on one cell) is only
  estimable per cell; one 96-state filter would cost (2n+1) = 193 sigma points of the
  whole pack per step for no coupling the model has (cells of a string share the string
  current, an input here). f is a joint parameter (random walk).
* 4 motors, x = (winding T_d, surface T_s in degC); only T_s is measured, T_d follows
  through the two-node model (eqs. 12-13) driven by the copper loss R i_w^2.
* the parasitic current (A, load + rheostat), a random walk, measured by
  i_bus - sum(i_bw): the model composes the bus current as the motor controllers'
  battery-side currents (their logic supply P_q included) plus i_pl + V_B / R_pl
  (``kernels.battery_step`` / ``advance``), so the residual is the parasitic current.
* 4 axle friction factors m (random walks), measured by the steady-state axle torque
  (below), updated only while the wheel turns steadily.

Rates. ``update`` is called at the sensor rate (20 Hz) and only accumulates (sums of
currents, heat, wheel speeds; the last valid voltage and temperature); the filters step
at ``filter_period_s`` (1 s) with the inputs averaged over the interval. Why 1 s: the
slowest dynamics that matter are minutes (charge, temperatures, parameters), the fastest
modelled one is R_cp C_cp ~ 1 s (integrated exactly over the step, as the model does);
averaging 20 samples divides the current noise by 4.5, and the 33 filters at 20 Hz
would take about half a core in Python (filterpy: ~0.7 ms per filter step and block).
Heat is averaged as i_w^2 (not squared after averaging).
Measured on this machine (2 shared cores; ``benchmarks/bench_estimator.py``, figures
in the package README): the batched engine costs 18-25 us per ``update`` call between
filter steps and 1.6-2.2 ms per filter step (all 33 filters), 144-188 us per 20 Hz
sample on average; the filterpy engine is 4-7x slower per sample (15-20 ms per step).
The step runs inside the ``update`` call that closes the interval: a node that must not
stall its sensor callback once a second can call ``update`` from its own thread.

Process models (the ``k11_core`` model equations, written again here on one cell's
floats; ``test_estimator`` checks them against ``kernels.battery_step`` and the
simulator's motor temperatures):

* cell (eqs. 14-27, progpy BatteryCircuit): SOC, C_b(SOC) cubic, R_cp(SOC), self-discharge
  through R_p; the two R-C pairs and q_b integrated exactly for the step's constant
  current, as ``kernels.battery_step``. Capacity fade f scales q_max, C_max and C_b and
  multiplies R_s and R_cp0 by (2 - f) (the model's 1 + fade; exact for a single fade).
* string current: the measured bus current split over the two strings the way the model
  solves the bus (Thevenin of each string from the cells' estimated states, eq. of
  ``battery_step``), so a weak string carries less.
* motor thermal: the linear two-node model, exact discretisation (matrix exponential) for
  the step's mean heat R <i_w^2>. The winding current comes from the measured
  battery-side current i_bw: i_bw V_B = V_w i_w / eta + P_q (motoring; eta V_w i_w when
  regenerating) with V_w = R i_w + k_w omega (steady state, L di/dt neglected: L/R = 1 ms),
  i.e. a quadratic in i_w; V_B = mean string voltage - R_str i_bus / 2 from the measured
  cell voltages (estimates where a cell is NaN or excluded).
* axle torque (eqs. 3-6 at steady state): tau_axle = k_t i_w - J_m d omega/dt
  - tau_rr0 sgn omega - k_rr omega - mu_s r (r omega - v) + side r mu_gr d cos(gamma) Omega,
  v = r mean(omega_w) (steady body: the slip forces sum to zero), Omega from the gyro;
  the filter's measurement model is ``AxleFriction.torque_nm(omega, m)``.

Robustness. A NaN channel gives no update (the block predicts; an input that is NaN for a
whole interval is held at its last value: the rover is most likely still doing what it
did); a wholly NaN reading only advances time. Channels blamed by an ISOLATED/IDENTIFIED
sensor-fault diagnosis are excluded (catalogue spelling, e.g. 'cell_voltage_01'; listed
in ``RoverEstimate.excluded_channels``). Divergence: the normalised innovation squared
summed over ``nis_window`` steps above the chi-square bound of probability
1 - ``nis_false_alarm``, a covariance that is not positive definite, or a non-finite
state -> the block is reset from the measurements (``resets``, ``health``). An abrupt
fault (a 0.1 A parasitic load, a brake) is such a divergence: the reset puts the
parameter at the value the measurement says in one step, which is what is wanted.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, fields
from typing import List, Optional, Sequence, Tuple

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter
from scipy.linalg import expm
from scipy.stats import chi2

from k11_core.faults import N_CELLS, WHEELS
from k11_core.rover import layout as LY
from k11_core.rover.friction import AxleFriction
from k11_core.rover.params import RoverParameters
from k11_core.types import SensorReading

from . import batch_ukf as BU
from .capacity_store import CapacityPrior
from .diagnosis_prior import (
    ESTIMATOR_CHANNELS,
    DiagnosisPrior,
    NominalPriors,
    Prior,
    prior_from_diagnosis,
)
from .estimate import RoverEstimate

NW = len(WHEELS)
NC = N_CELLS
CPS = LY.CPS
_SIDE = (1.0, -1.0, 1.0, -1.0)


@dataclass(frozen=True)
class EstimatorConfig:
    """Filter settings: x0, P0, Q, R and the divergence test. SI units (charges in C,
    temperatures in degC); a "std" is one sigma."""

    filter_period_s: float = 1.0
    """Filter step, s (inputs averaged over it). See the module docstring."""
    # --- x0 / P0, cells
    initial_soc: Optional[float] = None
    """x0 of every cell's SOC; None = from the first measured voltages (rest-voltage
    inversion after removing the polarisation of the measured current)."""
    soc_std0: float = 0.1
    """P0: SOC std (fraction of C_max): 0.1 covers a guess from the mission plan; from the
    first voltage it is tighter, but the polarisation at start is not known."""
    qcp_std0_c: float = 1.0
    """P0: q_cp std, C (q_cp = i R_cp C_cp ~ 1 C/A)."""
    qcs_std0_c: float = 10.0
    """P0: q_cs std, C (q_cs = i R_s C_s ~ 13 C/A)."""
    # --- Q, cells (per filter step, scaled by sqrt(dt / 1 s) for other steps)
    cell_current_std_a: float = 0.01
    """Q: error of the step's mean cell current (bus-current noise / sqrt(20) / 2 plus the
    within-step variation), A; q_b, q_cp, q_cs get it through the step's gains."""
    qcs_std_c: float = 0.05
    """Q: extra q_cs noise per step, C (R_s C_s not exactly the cell's)."""
    capacity_rw_std: float = 2e-4
    """Q: random walk of f per sqrt(s). Capacity hardly moves within a mission; this
    keeps the filter able to follow a fade appearing mid-mission (~0.01 in 40 min).
    The walk keeps the SOC: q_b moves with f (as the model's capacity fade does)."""
    # --- R, cells
    cell_voltage_std_v: float = 0.004
    """R: cell voltage, V: sensor sigma 2 mV, 1 mV LSB, plus the model error of a step's
    mean current (the load is not constant within a second when it changes)."""
    # --- thermal
    winding_temp_std0: float = 5.0
    """P0: winding temperature std, degC (not measured)."""
    surface_temp_std0: float = 0.5
    """P0: surface temperature std, degC (measured at start)."""
    winding_temp_q_std: float = 0.05
    """Q: winding temperature per sqrt(s), degC (heat-input error: motor current noise)."""
    surface_temp_q_std: float = 0.01
    """Q: surface temperature per sqrt(s), degC."""
    motor_temp_std: float = 0.25
    """R: motor surface thermocouple, degC: sigma 0.2, LSB 0.1, a little model error."""
    # --- parasitic current
    parasitic_std0_a: float = 0.02
    """P0 (nominal prior): parasitic current std, A."""
    parasitic_q_std_a: float = 1e-3
    """Q: random walk per sqrt(s), A: tracking time ~10 s at a 1 s step."""
    parasitic_residual_std_a: float = 0.03
    """R per sample: i_bus - sum(i_bw), A: sigma 0.02 and 4 x 0.01 A; divided by the
    number of samples averaged, plus ``parasitic_model_std_a`` in quadrature."""
    parasitic_model_std_a: float = 0.002
    """R floor: sampling skew between the bus and motor-current channels, A."""
    # --- friction
    friction_std0: float = 0.2
    """P0 (nominal prior): friction factor std (1 = healthy)."""
    friction_q_std: float = 0.01
    """Q: random walk of m per sqrt(s)."""
    friction_torque_std_nm: float = 0.06
    """R: axle torque of a step, N m: winding current from i_bw (~8 A per A at 0.5 m/s,
    noise 0.01 A / sqrt(20)) times k_t, plus steady-state model error."""
    friction_min_speed_rad_s: float = 0.5
    """Friction updates only above this |wheel speed| (the torque is ~tau_f0 below)."""
    friction_max_speed_std_rad_s: float = 0.05
    """... and with the wheel speed's std within the step below this (steady)."""
    friction_max_accel_rad_s2: float = 0.1
    """... and |d omega / dt| over the step below this ..."""
    friction_max_turn_command_rad_s: float = 0.2
    """... and only while the rover drives straight: left and right commands within this
    of each other over the step and ``friction_turn_settle_s`` before. On an arc the inner
    wheels are dragged and their controllers draw only the quiescent current, so the
    torque balance fails (graph run 2026-12-18: BL's factor went to 0 after the first
    waypoint's turn, and predictions fell back to the held command)."""
    friction_turn_settle_s: float = 2.0
    friction_min_factor: float = 0.1
    """Floor of the estimated friction factor (a healthy axle is 1; 0 would be an axle
    with no friction at all)."""
    # --- divergence
    nis_window: int = 10
    """Steps of normalised innovation squared summed for the divergence test."""
    nis_false_alarm: float = 1e-4
    """Probability that a healthy block trips the chi-square bound over one window, and
    that one healthy innovation falls beyond the gate (NIS > 15.1: not used)."""
    gate_steps: int = 3
    """Innovations beyond the gate in a row that count as divergence (a fault or a step
    the model did not see: reset); fewer are glitches, skipped."""
    stale_after_s: float = 5.0
    """health() warns when a block has had no measurement for this long, s."""
    reset_warn_s: float = 30.0
    """health() reports a reset for this long after it, s."""

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == 'initial_soc':
                if v is not None and not (isinstance(v, (int, float)) and 0.0 <= v <= 1.0):
                    raise ValueError(f'initial_soc must be None or in [0, 1], got {v!r}')
                continue
            if f.name in ('nis_window', 'gate_steps'):
                if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                    raise ValueError(f'{f.name} must be an int >= 1, got {v!r}')
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v < 0:
                raise ValueError(f'EstimatorConfig.{f.name} must be a finite number >= 0, '
                                 f'got {v!r}')
        for name in ('filter_period_s', 'cell_voltage_std_v', 'motor_temp_std',
                     'friction_torque_std_nm', 'parasitic_residual_std_a'):
            if getattr(self, name) <= 0:
                raise ValueError(f'EstimatorConfig.{name} must be > 0')
        if not 0 < self.nis_false_alarm < 1:
            raise ValueError('nis_false_alarm must be in (0, 1)')


ENGINES = ('batched', 'filterpy')
"""How the filters step: ``batched`` (``batch_ukf``: each block's filters at once, the
default) or ``filterpy`` (one ``UnscentedKalmanFilter`` call per filter: the reference
the batched engine is tested against)."""


@dataclass(frozen=True)
class Reset:
    """One divergence reset: when (s, sensor clock), which block, why."""

    t_s: float
    block: str
    reason: str


# ------------------------------------------------------------------ cell model
def _cell_consts(pv: np.ndarray) -> Tuple[float, ...]:
    return tuple(float(pv[k]) for k in (LY.P_QMAX, LY.P_CMAX, LY.P_CB0, LY.P_CB1, LY.P_CB2,
                                        LY.P_CB3, LY.P_RS, LY.P_CSF, LY.P_RCP0, LY.P_RCP1,
                                        LY.P_RCP2, LY.P_CCP, LY.P_RP))


def cell_fx(x, dt, i_a, k):
    """One cell (q_b, q_cp, q_cs, f) after dt s at constant string current i_a (A,
    discharge > 0): the equations of ``kernels.battery_step`` for one cell. k =
    ``_cell_consts``. Returns a new array."""
    qmax0, cmax0, cb0, cb1, cb2, cb3, rs0, csf, rcp0, rcp1, rcp2, ccp, rp = k
    qb, qcp, qcs, f = float(x[0]), float(x[1]), float(x[2]), float(x[3])
    f = min(max(f, 0.05), 1.95)
    cmax = f * cmax0
    soc = (cmax - f * qmax0 + qb) / cmax
    cb = max(f * (((cb0 * soc + cb1) * soc + cb2) * soc + cb3), 1e-3)
    rf = 2.0 - f
    rs = rs0 * rf
    rcp = rcp0 * rf + rcp1 * math.exp(rcp2 * (1.0 - soc))
    tcp, tcs = rcp * ccp, rs * csf
    acp, acs = math.exp(-dt / tcp), math.exp(-dt / tcs)
    ib = i_a + (qb / cb - qcp / ccp - qcs / csf) / rp
    return np.array([qb - ib * dt, qcp * acp + ib * tcp * (1.0 - acp),
                     qcs * acs + ib * tcs * (1.0 - acs), x[3]])


def cell_hx(x, k):
    """Terminal voltage (eq. 20) of a cell state, V."""
    qmax0, cmax0, cb0, cb1, cb2, cb3 = k[:6]
    ccp, csf = k[11], k[7]
    qb, f = float(x[0]), min(max(float(x[3]), 0.05), 1.95)
    cmax = f * cmax0
    soc = (cmax - f * qmax0 + qb) / cmax
    cb = max(f * (((cb0 * soc + cb1) * soc + cb2) * soc + cb3), 1e-3)
    return np.array([qb / cb - x[1] / ccp - x[2] / csf])


def cell_fx_bank(X: np.ndarray, dt: float, i_a, k) -> np.ndarray:
    """``cell_fx`` on an array of states (..., 4), i_a broadcast against X[..., 0]."""
    qmax0, cmax0, cb0, cb1, cb2, cb3, rs0, csf, rcp0, rcp1, rcp2, ccp, rp = k
    qb, qcp, qcs = X[..., 0], X[..., 1], X[..., 2]
    f = np.clip(X[..., 3], 0.05, 1.95)
    cmax = f * cmax0
    soc = (cmax - f * qmax0 + qb) / cmax
    cb = np.maximum(f * (((cb0 * soc + cb1) * soc + cb2) * soc + cb3), 1e-3)
    rf = 2.0 - f
    rs = rs0 * rf
    rcp = rcp0 * rf + rcp1 * np.exp(rcp2 * (1.0 - soc))
    tcp, tcs = rcp * ccp, rs * csf
    acp, acs = np.exp(-dt / tcp), np.exp(-dt / tcs)
    ib = i_a + (qb / cb - qcp / ccp - qcs / csf) / rp
    return np.stack([qb - ib * dt, qcp * acp + ib * tcp * (1.0 - acp),
                     qcs * acs + ib * tcs * (1.0 - acs), X[..., 3]], axis=-1)


def cell_hx_bank(X: np.ndarray, k) -> np.ndarray:
    """``cell_hx`` on an array of states (..., 4): terminal voltages (...), V."""
    qmax0, cmax0, cb0, cb1, cb2, cb3 = k[:6]
    ccp, csf = k[11], k[7]
    f = np.clip(X[..., 3], 0.05, 1.95)
    cmax = f * cmax0
    soc = (cmax - f * qmax0 + X[..., 0]) / cmax
    cb = np.maximum(f * (((cb0 * soc + cb1) * soc + cb2) * soc + cb3), 1e-3)
    return X[..., 0] / cb - X[..., 1] / ccp - X[..., 2] / csf


def _is_pd(P: np.ndarray) -> bool:
    try:
        np.linalg.cholesky(0.5 * (P + P.T))
        return True
    except np.linalg.LinAlgError:
        return False


def _rest_table(k) -> Tuple[np.ndarray, np.ndarray]:
    """(rest voltage q_b / C_b, SOC) on a grid, increasing part only: f cancels in
    q_b / C_b, so a measured rest voltage gives the SOC whatever the capacity."""
    qmax0, cmax0, cb0, cb1, cb2, cb3 = k[:6]
    soc = np.linspace(0.0, 1.0, 2001)
    v = (qmax0 - cmax0 * (1.0 - soc)) / np.maximum(((cb0 * soc + cb1) * soc + cb2) * soc
                                                    + cb3, 1e-3)
    keep = np.concatenate([[True], np.diff(v) > 0])
    start = int(np.argmax(np.cumsum(~keep[::-1])[::-1] == 0)) if not keep.all() else 0
    return v[start:], soc[start:]


# --------------------------------------------------------------------- blocks
def _ident(x, dt):
    return x


def _ident_h(x):
    return x


class _Block:
    """One UKF with its NIS window and its last-measurement time."""

    def __init__(self, name: str, n: int, fx, hx, alpha: float, window: int):
        pts = MerweScaledSigmaPoints(n, alpha=alpha, beta=2.0, kappa=3.0 - n if n < 3 else 0.0)
        self.name = name
        self.ukf = UnscentedKalmanFilter(dim_x=n, dim_z=1, dt=1.0, hx=hx, fx=fx, points=pts)
        self.nis: deque = deque(maxlen=window)
        self.n_gated = 0
        self.t_meas = -math.inf

    def set(self, x, P) -> None:
        self.ukf.x = np.array(x, dtype=float)
        self.ukf.P = np.array(P, dtype=float)
        self.nis.clear()
        self.n_gated = 0


def _merwe(n: int) -> 'BU.MerweWeights':
    """The bank's weights of ``_Block``'s sigma points (alpha 1, beta 2, kappa 3 - n)."""
    return BU.MerweWeights.of(n, alpha=1.0, beta=2.0, kappa=3.0 - n if n < 3 else 0.0)


_W4, _W2, _W1 = _merwe(4), _merwe(2), _merwe(1)


class Estimator:
    """Joint state-parameter estimator (see the module docstring).

    ``params``: the rover model's parameters; ``config``: filter settings;
    ``capacity_prior``: per-cell capacity factor prior (``capacity_store.load_capacity``;
    None = nominal, factor 1, std ``config``-independent ``NOMINAL_CAPACITY_STD``)."""

    def __init__(self, params: Optional[RoverParameters] = None,
                 config: Optional[EstimatorConfig] = None,
                 capacity_prior: Optional[CapacityPrior] = None,
                 engine: str = 'batched') -> None:
        if engine not in ENGINES:
            raise ValueError(f'engine must be one of {ENGINES}, not {engine!r}')
        self.engine = engine
        p = params if params is not None else RoverParameters.default()
        if not isinstance(p, RoverParameters):
            raise ValueError('params must be a RoverParameters')
        cfg = config if config is not None else EstimatorConfig()
        if not isinstance(cfg, EstimatorConfig):
            raise ValueError('config must be an EstimatorConfig')
        cap = capacity_prior if capacity_prior is not None else CapacityPrior.nominal()
        if not isinstance(cap, CapacityPrior):
            raise ValueError('capacity_prior must be a CapacityPrior (capacity_store)')
        self.params, self.config, self.capacity_prior = p, cfg, cap
        pv = LY.param_vector(p)
        self._pv = pv
        self._k = _cell_consts(pv)
        self._rest_v, self._rest_soc = _rest_table(self._k)
        self._pq, self._rm = p.controller_quiescent_power_w, p.motor_resistance_ohm
        self._kw, self._rstr_half = p.motor_back_emf_v_s_rad, 0.5 * p.string_resistance_ohm
        self._eta_list = [p.controller_efficiency] * NW
        self._axle = AxleFriction.from_rover_parameters(p)
        self.nominal = NominalPriors(
            parasitic=Prior(0.0, cfg.parasitic_std0_a), friction=Prior(1.0, cfg.friction_std0),
            capacity=tuple(Prior(float(m), float(s)) for m, s in zip(cap.mean, cap.std)))
        self._prior = DiagnosisPrior(status=0)
        self._eta = np.full(NW, p.controller_efficiency)
        self._controller = 'proportional'
        k = self._k
        w = cfg.nis_window
        self._cells = [_Block(f'cell_{c + 1:02d}', 4, lambda x, dt, i_a: cell_fx(x, dt, i_a, k),
                              lambda x: cell_hx(x, k), 1.0, w) for c in range(NC)]
        self._thermal = [_Block(f'thermal_{wh}', 2, self._thermal_fx, _ident_h, 1.0, w)
                         for wh in WHEELS]
        for b in self._thermal:
            b.ukf.hx = lambda x: x[1:2]
        self._par = _Block('parasitic', 1, _ident, _ident_h, 1.0, w)
        self._fric = [_Block(f'friction_{wh}', 1, _ident, self._friction_hx, 1.0, w)
                      for wh in WHEELS]
        self._nis_bound = chi2.ppf(1.0 - cfg.nis_false_alarm, w)
        self._gate = chi2.ppf(1.0 - cfg.nis_false_alarm, 1)
        self._phi_dt = math.nan
        self.resets: List[Reset] = []
        self._excluded: Tuple[str, ...] = ()
        self._use_v = np.ones(NC, bool)
        self._use_tc = np.ones(NC, bool)
        self._use_ts = [True] * NW
        self._use_ibw = [True] * NW
        self._use_w = [True] * NW
        self._use_ibus = True
        self._use_gyro = True
        self._started = False
        self._straight_from = -math.inf     # friction updates wait until then (a turn)
        self._t = math.nan
        self._t_step = math.nan
        self._t_data = -math.inf
        # last values (held inputs), estimates of the outputs
        self._vhat = np.full(NC, 3.8)
        self._vbus_hat = float(CPS * 3.8)
        self._i_bus = 0.0
        self._heat = np.zeros(NW)
        self._wheel = np.zeros(NW)
        self._tcell = np.full(NC, p.ambient_temp_degc)
        self._reset_acc()
        self._init_nominal()

    # ----------------------------------------------------------------- set-up
    def _init_nominal(self) -> None:
        """x0 / P0 before any data (so estimate() works from the start)."""
        cfg = self.config
        soc = cfg.initial_soc if cfg.initial_soc is not None else self.params.nominal_initial_soc
        for c, b in enumerate(self._cells):
            self._set_cell(b, c, soc, cfg.soc_std0, 0.0)
        ta = self.params.ambient_temp_degc
        for b in self._thermal:
            b.set([ta, ta], np.diag([cfg.winding_temp_std0 ** 2, cfg.surface_temp_std0 ** 2]))
        self._par.set([self.nominal.parasitic.mean], [[self.nominal.parasitic.std ** 2]])
        for b in self._fric:
            b.set([1.0], [[cfg.friction_std0 ** 2]])

    def _set_cell(self, b: _Block, c: int, soc: float, soc_std: float, i_a: float,
                  f: Optional[float] = None, f_std: Optional[float] = None) -> None:
        """Cell x0 / P0 at SOC soc with the steady polarisation of current i_a; P0 in
        (SOC, f) mapped to (q_b, f) so that an uncertain f does not make the SOC so."""
        cfg, k = self.config, self._k
        f = self.nominal.capacity[c].mean if f is None else f
        f_std = self.nominal.capacity[c].std if f_std is None else f_std
        qmax0, cmax0 = k[0], k[1]
        kq = qmax0 - cmax0 * (1.0 - soc)
        rf = 2.0 - f
        rcp = k[8] * rf + k[9] * math.exp(k[10] * (1.0 - soc))
        x = [f * kq, i_a * rcp * k[11], i_a * k[6] * rf * k[7], f]
        J = np.array([[f * cmax0, kq], [0.0, 1.0]])
        Pqf = J @ np.diag([soc_std ** 2, f_std ** 2]) @ J.T
        P = np.zeros((4, 4))
        P[np.ix_([0, 3], [0, 3])] = Pqf
        P[1, 1], P[2, 2] = cfg.qcp_std0_c ** 2, cfg.qcs_std0_c ** 2
        b.set(x, P)

    def _soc_from_voltage(self, v: float, i_a: float, f: float) -> float:
        """SOC of a cell whose terminal voltage is v at a steady current i_a."""
        k = self._k
        rf = 2.0 - f
        vb = v + i_a * (k[6] * rf + k[8] * rf)    # R_s + R_cp0 (R_cp1 term ~1e-17 ohm)
        return float(np.interp(vb, self._rest_v, self._rest_soc))

    def _start(self, t: float) -> bool:
        """Initialise from the first interval with cell voltages."""
        if not np.any(self._acc_vseen):
            return False
        cfg = self.config
        i_cell = 0.5 * self._acc_ibus / self._acc_nibus if self._acc_nibus else 0.0
        for c, b in enumerate(self._cells):
            f = self.nominal.capacity[c].mean
            if cfg.initial_soc is not None:
                soc = cfg.initial_soc
            elif self._acc_vseen[c]:
                soc = self._soc_from_voltage(self._acc_v[c], i_cell, f)
            else:   # that cell's channel is NaN: the mean of the others
                soc = float(np.mean([self._soc_from_voltage(v, i_cell, f)
                                     for v in self._acc_v[self._acc_vseen]]))
            self._set_cell(b, c, soc, cfg.soc_std0, i_cell)
        for wi, b in enumerate(self._thermal):
            if self._acc_tseen[wi]:
                ts = float(self._acc_ts[wi])
                b.set([ts, ts], np.diag([cfg.winding_temp_std0 ** 2,
                                         cfg.surface_temp_std0 ** 2]))
        self._vhat = np.array([cell_hx(b.ukf.x, self._k)[0] for b in self._cells])
        self._started = True
        return True

    # ------------------------------------------------------------ thermal model
    def _thermal_matrices(self, dt: float):
        if dt != self._phi_dt:
            p = self.params
            cd, hd = p.winding_heat_capacity_j_k, p.winding_to_surface_w_k
            cs, ha = p.surface_heat_capacity_j_k, p.surface_to_ambient_w_k
            M = np.zeros((4, 4))
            M[:2, :2] = [[-hd / cd, hd / cd], [hd / cs, -(hd + ha) / cs]]
            M[:2, 2:] = [[1.0 / cd, 0.0], [0.0, ha / cs]]
            E = expm(M * dt)
            self._phi, self._gam, self._phi_dt = E[:2, :2], E[:2, 2:], dt
        return self._phi, self._gam

    def _thermal_fx(self, x, dt, heat_w):
        phi, gam = self._thermal_matrices(dt)
        return phi @ x + gam @ np.array([heat_w, self.params.ambient_temp_degc])

    def _friction_hx(self, x, speed=1.0):
        return np.array([self._axle.torque_nm(speed, float(x[0]))])

    # -------------------------------------------------------------- per sample
    _WHEEL_ACC = ('_acc_ts', '_acc_tseen', '_acc_iw', '_acc_ibw', '_acc_iw2', '_acc_niw',
                  '_acc_w', '_acc_w2', '_acc_nw', '_acc_w0', '_acc_w1', '_acc_ibw_max')

    def _reset_acc(self) -> None:
        # cells: numpy (24 wide); wheels: Python lists of floats (4 wide), cheaper per
        # sample than numpy calls; turned into arrays once per filter step
        self._acc_v = np.full(NC, np.nan)
        self._acc_vseen = np.zeros(NC, bool)
        self._acc_ibus = 0.0
        self._acc_nibus = 0
        self._acc_res = 0.0
        self._acc_nres = 0
        self._acc_gyro = 0.0
        self._acc_ngyro = 0
        nan = math.nan
        self._acc_ts, self._acc_tseen = [nan] * NW, [False] * NW
        self._acc_iw, self._acc_ibw, self._acc_iw2 = [0.0] * NW, [0.0] * NW, [0.0] * NW
        self._acc_niw, self._acc_ibw_max = [0] * NW, [0.0] * NW
        self._acc_w, self._acc_w2, self._acc_nw = [0.0] * NW, [0.0] * NW, [0] * NW
        self._acc_w0, self._acc_w1 = [nan] * NW, [nan] * NW
        self._acc_turn = 0.0

    def update(self, reading: SensorReading, command_rad_s, t_s: float) -> None:
        """Take one sensor sample (20 Hz); the filters step every ``filter_period_s``.
        ``command_rad_s``: the wheel command in force (4, rad/s; NaN = unknown), used
        where a wheel-speed channel is NaN or excluded. ``t_s`` (s, sensor clock) must not
        go backwards. NaN channels are skipped."""
        if not isinstance(reading, SensorReading):
            raise ValueError(f'reading must be a SensorReading, got {type(reading).__name__}')
        t = float(t_s)
        if not math.isfinite(t):
            raise ValueError(f't_s must be finite, got {t_s!r}')
        if t < self._t:
            raise ValueError(f't_s went backwards: {t} after {self._t}')
        try:
            cmd = [float(u) for u in command_rad_s]
        except (TypeError, ValueError):
            raise ValueError(f'command_rad_s must be 4 numbers, got {command_rad_s!r}') from None
        if len(cmd) != NW:
            raise ValueError(f'command_rad_s must have 4 values, got {len(cmd)}')
        self._t = t
        if self._t_step != self._t_step:
            self._t_step = t
        turn = abs(0.5 * (cmd[0] + cmd[2]) - 0.5 * (cmd[1] + cmd[3]))
        if turn == turn and turn > self._acc_turn:
            self._acc_turn = turn
        v = reading.cell_voltage_v
        ok = (v == v) & self._use_v          # v == v: not NaN (cheaper than isfinite)
        n_ok = int(np.count_nonzero(ok))
        if n_ok:
            np.copyto(self._acc_v, v, where=ok)
            self._acc_vseen |= ok
            self._t_data = t
        tc = reading.cell_temperature_degc
        np.copyto(self._tcell, tc, where=(tc == tc) & self._use_tc)
        ibus = float(reading.bus_current_a)
        ibus_ok = self._use_ibus and ibus == ibus
        if ibus_ok:
            self._acc_ibus += ibus
            self._acc_nibus += 1
        # bus voltage: mean string voltage less the string resistance drop
        vsum = float(v.sum()) if n_ok == NC else float(np.where(ok, v, self._vhat).sum())
        vbus = 0.5 * vsum - self._rstr_half * (ibus if ibus_ok else self._i_bus)
        if vbus > 1.0:
            self._vbus_hat = vbus
        ts = reading.motor_temperature_degc.tolist()
        ws = reading.wheel_speed_rad_s.tolist()
        ibws = reading.motor_current_a.tolist()
        all_i = True
        sum_ibw = 0.0
        for k in range(NW):
            x = ts[k]
            if x == x and self._use_ts[k]:
                self._acc_ts[k] = x
                self._acc_tseen[k] = True
            w = ws[k]
            if w == w and self._use_w[k]:
                self._acc_w[k] += w
                self._acc_w2[k] += w * w
                self._acc_nw[k] += 1
                if self._acc_w0[k] != self._acc_w0[k]:
                    self._acc_w0[k] = w
                self._acc_w1[k] = w
                self._wheel[k] = w
            else:
                w = cmd[k] if cmd[k] == cmd[k] else float(self._wheel[k])
            i = ibws[k]
            if i == i and self._use_ibw[k]:
                iw = self._winding_current(i, w, vbus if vbus > 1.0 else self._vbus_hat, k)
                self._acc_iw[k] += iw
                self._acc_iw2[k] += iw * iw
                self._acc_ibw[k] += i
                self._acc_niw[k] += 1
                if i > self._acc_ibw_max[k]:
                    self._acc_ibw_max[k] = i
                sum_ibw += i
            else:
                all_i = False
        if ibus_ok and all_i:
            self._acc_res += ibus - sum_ibw
            self._acc_nres += 1
        gz = float(reading.gyro_rad_s[2])
        if self._use_gyro and gz == gz:
            self._acc_gyro += gz
            self._acc_ngyro += 1
        if t - self._t_step >= self.config.filter_period_s - 1e-9:
            self._step(t)

    def _winding_current(self, ibw: float, w: float, vbus: float, k: int) -> float:
        """Winding current (A) from the battery-side current: V_w i_w = eta (i_bw V_B - P_q)
        motoring (/ eta regenerating), V_w = R i_w + k_w omega, solved for i_w (the root
        that vanishes with the power)."""
        pin = ibw * vbus - self._pq
        eta = self._eta_list[k]
        pel = eta * pin if pin >= 0.0 else pin / eta
        r = self._rm
        b = self._kw * w
        disc = b * b + 4.0 * r * pel
        if disc < 0.0:
            return -b / (2.0 * r)
        den = b + math.copysign(math.sqrt(disc), b)
        return 2.0 * pel / den if abs(den) > 1e-12 else 0.0

    # -------------------------------------------------------------- filter step
    def _step(self, t: float) -> None:
        dt = t - self._t_step
        if not self._started:
            if not self._start(t):
                self._t_step = t
                self._reset_acc()
                return
            self._t_step = t
            self._reset_acc()
            return
        for name in self._WHEEL_ACC:
            setattr(self, name, np.array(getattr(self, name)))
        if self._acc_nibus:
            self._i_bus = self._acc_ibus / self._acc_nibus
        elif (self._acc_niw > 0).all():
            # bus current unavailable: the motors' battery side plus the parasitic estimate
            self._i_bus = float((self._acc_ibw / self._acc_niw).sum()) + float(
                self._par.ukf.x[0])
        if (self._acc_niw > 0).any():
            n = np.maximum(self._acc_niw, 1)
            self._heat = np.where(self._acc_niw > 0, self.params.motor_resistance_ohm
                                  * self._acc_iw2 / n, self._heat)
        self._step_cells(t, dt, self._i_bus)
        self._step_thermal(t, dt)
        self._step_parasitic(t, dt)
        self._step_friction(t, dt)
        self._t_step = t
        self._reset_acc()

    def _string_currents(self, dt: float, i_bus: float) -> Tuple[float, float]:
        """The bus current split over the strings as ``battery_step`` solves the bus."""
        k = self._k
        qmax0, cmax0, cb0, cb1, cb2, cb3, rs0, csf, rcp0, rcp1, rcp2, ccp, rp = k
        X = np.array([b.ukf.x for b in self._cells])
        qb, qcp, qcs = X[:, 0], X[:, 1], X[:, 2]
        f = np.clip(X[:, 3], 0.05, 1.95)
        cmax = f * cmax0
        soc = (cmax - f * qmax0 + qb) / cmax
        cb = np.maximum(f * (((cb0 * soc + cb1) * soc + cb2) * soc + cb3), 1e-3)
        dcb = f * ((3.0 * cb0 * soc + 2.0 * cb1) * soc + cb2)
        vb = qb / cb
        dvb = np.maximum(1.0 / cb - qb * dcb / (cb * cb * cmax), 0.0)
        rf = 2.0 - f
        rcp = rcp0 * rf + rcp1 * np.exp(rcp2 * (1.0 - soc))
        tcp, tcs = rcp * ccp, rs0 * rf * csf
        acp, acs = np.exp(-dt / tcp), np.exp(-dt / tcs)
        gcp, gcs = tcp * (1.0 - acp), tcs * (1.0 - acs)
        ip = (vb - qcp / ccp - qcs / csf) / rp
        a = (vb - dvb * ip * dt) - (qcp * acp + ip * gcp) / ccp - (qcs * acs + ip * gcs) / csf
        bb = dvb * dt + gcp / ccp + gcs / csf
        rstr = self.params.string_resistance_ohm
        g0, g1 = 1.0 / (bb[:CPS].sum() + rstr), 1.0 / (bb[CPS:].sum() + rstr)
        a0, a1 = a[:CPS].sum(), a[CPS:].sum()
        vbus = (a0 * g0 + a1 * g1 - i_bus) / (g0 + g1)
        return (a0 - vbus) * g0, (a1 - vbus) * g1

    def _cell_q(self, x, dt: float) -> np.ndarray:
        cfg, k = self.config, self._k
        s = math.sqrt(dt / 1.0)
        f = min(max(float(x[3]), 0.05), 1.95)
        kq = k[0] - k[1] * (1.0 - (f * k[1] - f * k[0] + float(x[0])) / (f * k[1]))
        rf = 2.0 - f
        tcp = (k[8] * rf) * k[11]
        tcs = k[6] * rf * k[7]
        g = np.array([dt, tcp * (1.0 - math.exp(-dt / tcp)), tcs * (1.0 - math.exp(-dt / tcs)),
                      0.0])
        Q = np.outer(g, g) * cfg.cell_current_std_a ** 2
        Q[2, 2] += (cfg.qcs_std_c * s) ** 2
        vf = cfg.capacity_rw_std ** 2 * dt
        Q[0, 0] += kq * kq * vf
        Q[0, 3] += kq * vf
        Q[3, 0] += kq * vf
        Q[3, 3] += vf
        return Q

    def _run_block(self, t: float, b: _Block, z: Optional[float], R: float, reset,
                   predict_args: dict, update_args: Optional[dict] = None) -> None:
        """Predict, and update with z when given. An innovation beyond the gate is not
        used (a glitch); ``gate_steps`` in a row, or the NIS of the used ones summed over
        the window above the chi-square bound (a slow drift), or a broken covariance or
        state -> reset()."""
        reason = ''
        try:
            b.ukf.predict(**predict_args)
            if z is not None:
                x0, P0 = b.ukf.x.copy(), b.ukf.P.copy()
                b.ukf.update(np.array([z]), R=np.array([[R]]), **(update_args or {}))
                nis = float(b.ukf.y @ b.ukf.SI @ b.ukf.y)
                b.t_meas = t
                if nis > self._gate:
                    b.ukf.x, b.ukf.P = x0, P0
                    b.n_gated += 1
                    if b.n_gated >= self.config.gate_steps:
                        reason = (f'{b.n_gated} innovations in a row beyond the gate (NIS '
                                  f'{nis:.1f} > {self._gate:.1f})')
                else:
                    b.n_gated = 0
                    b.nis.append(nis)
                    if len(b.nis) == b.nis.maxlen and sum(b.nis) > self._nis_bound:
                        reason = (f'NIS {sum(b.nis):.1f} over {len(b.nis)} steps above the '
                                  f'chi-square bound {self._nis_bound:.1f}')
            if not np.all(np.isfinite(b.ukf.x)):
                reason = 'non-finite state'
            else:
                np.linalg.cholesky(0.5 * (b.ukf.P + b.ukf.P.T))
        except np.linalg.LinAlgError:
            reason = 'covariance not positive definite'
        if reason:
            self.resets.append(Reset(t, b.name, reason))
            reset()

    def _run_bank(self, t: float, blocks: Sequence[_Block], weights: 'BU.MerweWeights',
                  fx, hx, z: np.ndarray, R: np.ndarray, Q: np.ndarray, resets) -> None:
        """``_run_block`` for several filters of the same size at once (``batch_ukf``):
        the same predict, update, gate, NIS window and checks, filter by filter the same
        outcome. ``fx`` / ``hx`` take (N, 2n+1, n) sigma points (row i = blocks[i]);
        z[i] NaN = no measurement; a broken covariance anywhere -> filter by filter."""
        X = np.array([b.ukf.x for b in blocks], dtype=float)
        P = np.array([b.ukf.P for b in blocks], dtype=float)
        try:
            xp, Pp, sig = BU.predict(X, P, Q, fx, weights)
            xn, Pn, y, S = BU.update(xp, Pp, sig, hx(sig), z, R, weights)
        except np.linalg.LinAlgError:
            if len(blocks) == 1:
                self.resets.append(Reset(t, blocks[0].name, 'covariance not positive definite'))
                resets[0]()
                return
            for i, b in enumerate(blocks):
                rows = slice(i, i + 1)
                self._run_bank(t, [b], weights, lambda sg, rows=rows: fx(sg, rows),
                               lambda sg, rows=rows: hx(sg, rows), z[rows], R[rows], Q[rows],
                               [resets[i]])
            return
        try:
            np.linalg.cholesky(0.5 * (Pn + np.swapaxes(Pn, 1, 2)))
            pd = np.ones(len(blocks), bool)
        except np.linalg.LinAlgError:
            pd = np.array([_is_pd(Pi) for Pi in Pn])
        nis = y * y / S
        gate, cfg = self._gate, self.config
        for i, b in enumerate(blocks):
            reason = ''
            x, Pi, ok_pd = xn[i], Pn[i], pd[i]
            if np.isfinite(z[i]):
                b.t_meas = t
                if nis[i] > gate:       # not used: the prior stands
                    x, Pi, ok_pd = xp[i], Pp[i], _is_pd(Pp[i])
                    b.n_gated += 1
                    if b.n_gated >= cfg.gate_steps:
                        reason = (f'{b.n_gated} innovations in a row beyond the gate (NIS '
                                  f'{nis[i]:.1f} > {gate:.1f})')
                else:
                    b.n_gated = 0
                    b.nis.append(float(nis[i]))
                    if len(b.nis) == b.nis.maxlen and sum(b.nis) > self._nis_bound:
                        reason = (f'NIS {sum(b.nis):.1f} over {len(b.nis)} steps above the '
                                  f'chi-square bound {self._nis_bound:.1f}')
            b.ukf.x, b.ukf.P = x.copy(), Pi.copy()
            if not np.all(np.isfinite(x)):
                reason = 'non-finite state'
            elif not ok_pd:
                reason = 'covariance not positive definite'
            if reason:
                self.resets.append(Reset(t, b.name, reason))
                resets[i]()

    def _run(self, t: float, blocks: Sequence[_Block], weights, z: Sequence[Optional[float]],
             R: Sequence[float], Q: Sequence[np.ndarray], resets, predict_args: Sequence[dict],
             update_args: Sequence[Optional[dict]], fx_bank, hx_bank) -> None:
        """Step ``blocks`` with the configured engine: filter by filter through filterpy,
        or as one bank (``fx_bank`` / ``hx_bank``: (sigmas, rows) -> the block's model on
        (N, 2n+1, n) sigma points, rows selecting the filters' own inputs)."""
        for b, q in zip(blocks, Q):
            b.ukf.Q = q
        if self.engine == 'filterpy':
            for i, b in enumerate(blocks):
                self._run_block(t, b, z[i], R[i], resets[i], predict_args[i], update_args[i])
            return
        zz = np.array([math.nan if v is None else v for v in z], dtype=float)
        self._run_bank(t, blocks, weights, fx_bank, hx_bank, zz, np.asarray(R, dtype=float),
                       np.array(Q, dtype=float), resets)

    def _step_cells(self, t: float, dt: float, i_bus: float) -> None:
        cfg, k = self.config, self._k
        i0, i1 = self._string_currents(dt, i_bus)
        R = cfg.cell_voltage_std_v ** 2
        i_a = np.where(np.arange(NC) < CPS, i0, i1)
        zs, Qs, resets = [], [], []
        for c, b in enumerate(self._cells):
            z = float(self._acc_v[c]) if self._acc_vseen[c] else None
            zs.append(z)
            Qs.append(self._cell_q(b.ukf.x, dt))

            def reset(b=b, c=c, z=z, i_a=float(i_a[c])):
                f = min(max(float(b.ukf.x[3]), 0.05), 1.95)
                f_std = math.sqrt(max(float(b.ukf.P[3, 3]), 0.0)) if np.all(
                    np.isfinite(b.ukf.P)) else self.nominal.capacity[c].std
                f_std = max(f_std, self.nominal.capacity[c].std * 0.5)
                v = z if z is not None else float(self._vhat[c])
                soc = self._soc_from_voltage(v, i_a, f)
                self._set_cell(b, c, soc, cfg.soc_std0 * 0.2, i_a, f, f_std)

            resets.append(reset)
        self._run(t, self._cells, _W4, zs, [R] * NC, Qs, resets,
                  [{'dt': dt, 'i_a': float(i_a[c])} for c in range(NC)], [None] * NC,
                  lambda sg, rows=slice(None): cell_fx_bank(sg, dt, i_a[rows, None], k),
                  lambda sg, rows=slice(None): cell_hx_bank(sg, k))
        self._vhat = cell_hx_bank(np.array([b.ukf.x for b in self._cells]), k)

    def _step_thermal(self, t: float, dt: float) -> None:
        cfg = self.config
        s2 = dt / 1.0
        R = cfg.motor_temp_std ** 2
        hd = self.params.winding_to_surface_w_k
        Q = np.diag([cfg.winding_temp_q_std ** 2 * s2, cfg.surface_temp_q_std ** 2 * s2])
        heat = np.array(self._heat, dtype=float)
        zs, resets = [], []
        for wi, b in enumerate(self._thermal):
            z = float(self._acc_ts[wi]) if self._acc_tseen[wi] else None
            zs.append(z)

            def reset(b=b, z=z, heat=float(heat[wi])):
                ts = z if z is not None else float(b.ukf.x[1])
                b.set([ts + heat / hd, ts], np.diag([cfg.winding_temp_std0 ** 2,
                                                     cfg.surface_temp_std0 ** 2]))

            resets.append(reset)
        phi, gam = self._thermal_matrices(dt)
        drive = np.stack([heat, np.full(NW, self.params.ambient_temp_degc)], axis=1) @ gam.T
        self._run(t, self._thermal, _W2, zs, [R] * NW, [Q] * NW, resets,
                  [{'dt': dt, 'heat_w': float(h)} for h in heat], [None] * NW,
                  lambda sg, rows=slice(None): sg @ phi.T + drive[rows, None, :],
                  lambda sg, rows=slice(None): sg[..., 1])

    def _step_parasitic(self, t: float, dt: float) -> None:
        cfg = self.config
        b = self._par
        z, R = None, 0.0
        if self._acc_nres:
            z = self._acc_res / self._acc_nres
            R = cfg.parasitic_residual_std_a ** 2 / self._acc_nres + cfg.parasitic_model_std_a ** 2

        def reset():
            x = z if z is not None else self.nominal.parasitic.mean
            b.set([x], [[max(R, cfg.parasitic_model_std_a ** 2) * 4.0]])

        self._run(t, [b], _W1, [z], [R], [np.array([[cfg.parasitic_q_std_a ** 2 * dt]])],
                  [reset], [{'dt': dt}], [None], lambda sg, rows=slice(None): sg,
                  lambda sg, rows=slice(None): sg[..., 0])

    def _step_friction(self, t: float, dt: float) -> None:
        cfg, p = self.config, self.params
        n = np.maximum(self._acc_nw, 1)
        wm = self._acc_w / n
        wstd = np.sqrt(np.maximum(self._acc_w2 / n - wm * wm, 0.0))
        accel = (self._acc_w1 - self._acc_w0) / max(dt, 1e-9)
        have_w = self._acc_nw > 1
        v_body = p.wheel_radius_m * float(np.mean(wm)) if have_w.all() else math.nan
        om = self._acc_gyro / self._acc_ngyro if self._acc_ngyro else 0.0
        cd = p.half_diagonal_m * math.cos(p.gamma_rad)
        r, mus = p.wheel_radius_m, p.slip_friction_n_s_m
        ilim = 0.95 * p.controller_supply_current_limit_a
        Q = np.array([[cfg.friction_q_std ** 2 * dt]])
        if self._acc_turn > cfg.friction_max_turn_command_rad_s:
            self._straight_from = t + cfg.friction_turn_settle_s
        straight = t >= self._straight_from
        zs, resets = [], []
        for wi, b in enumerate(self._fric):
            w = float(wm[wi])
            steady = (straight and have_w[wi] and self._acc_niw[wi] > 0
                      and math.isfinite(v_body)
                      and abs(w) >= cfg.friction_min_speed_rad_s
                      and wstd[wi] <= cfg.friction_max_speed_std_rad_s
                      and abs(accel[wi]) <= cfg.friction_max_accel_rad_s2
                      and self._acc_ibw_max[wi] < ilim)
            z = None
            if steady:
                iw = self._acc_iw[wi] / self._acc_niw[wi]
                sg = w / math.sqrt(w * w + p.coulomb_smoothing_rad_s ** 2)
                z = (p.motor_torque_constant_nm_a * iw - p.wheel_inertia_kg_m2 * accel[wi]
                     - p.rolling_static_torque_nm * sg - p.rolling_viscous_nms * w
                     - mus * r * (r * w - v_body) + _SIDE[wi] * r * p.rotational_friction_n_s_m
                     * cd * om)
            zs.append(z)

            def reset(b=b, z=z, w=w):
                m = 1.0
                if z is not None:
                    added = z - self._axle.torque_nm(w, 1.0)
                    m = self._axle.factor_from_added_torque(added, w) if added > 0 else 1.0
                b.set([m], [[cfg.friction_std0 ** 2]])

            resets.append(reset)
        speed = np.array(wm, dtype=float)
        self._run(t, self._fric, _W1, zs, [cfg.friction_torque_std_nm ** 2] * NW, [Q] * NW,
                  resets, [{'dt': dt}] * NW, [{'speed': float(v)} for v in speed],
                  lambda sg, rows=slice(None): sg,
                  lambda sg, rows=slice(None): self._friction_torque_bank(sg[..., 0],
                                                                          speed[rows, None]))
        for b in self._fric:
            if b.ukf.x[0] < cfg.friction_min_factor:     # see friction_min_factor
                b.ukf.x[0] = cfg.friction_min_factor

    def _friction_torque_bank(self, m: np.ndarray, speed: np.ndarray) -> np.ndarray:
        """``AxleFriction.torque_nm(speed, m)`` elementwise (kernels.axle_friction_terms)."""
        a = self._axle
        added = (m - 1.0) * (a.coulomb_nm + a.viscous_nms * a.reference_speed_rad_s)
        tc = a.coulomb_nm + a.fault_coulomb_share * added
        mv = a.viscous_nms + (1.0 - a.fault_coulomb_share) * added / a.reference_speed_rad_s
        return np.copysign(tc, speed) * (speed != 0.0) + mv * speed

    # ----------------------------------------------------------------- outputs
    def estimate(self) -> RoverEstimate:
        """The estimate at the last filter step (the prior before any data)."""
        cm = np.array([b.ukf.x for b in self._cells])
        cc = np.array([0.5 * (b.ukf.P + b.ukf.P.T) for b in self._cells])
        tm = np.array([b.ukf.x for b in self._thermal])
        tcv = np.array([0.5 * (b.ukf.P + b.ukf.P.T) for b in self._thermal])
        fr = np.array([float(b.ukf.x[0]) for b in self._fric])
        frs = np.array([math.sqrt(max(float(b.ukf.P[0, 0]), 0.0)) for b in self._fric])
        t = self._t_step if math.isfinite(self._t_step) else 0.0
        return RoverEstimate(
            t_s=t, cell_mean=cm, cell_cov=cc, thermal_mean=tm, thermal_cov=tcv,
            cell_temp_degc=self._tcell.copy(), parasitic_current_a=float(self._par.ukf.x[0]),
            parasitic_current_std_a=math.sqrt(max(float(self._par.ukf.P[0, 0]), 0.0)),
            friction_factor=fr, friction_factor_std=frs, wheel_speed_rad_s=self._wheel.copy(),
            controller=self._controller, excluded_channels=self._excluded)

    def set_controller(self, name: str) -> None:
        """The locomotion law in force ('proportional' or 'friction_robust')."""
        if name not in ('proportional', 'friction_robust'):
            raise ValueError(f"controller must be 'proportional' or 'friction_robust', "
                             f'got {name!r}')
        self._controller = name

    def health(self) -> Tuple[int, str]:
        """(level 0 ok .. 3 no estimate, message)."""
        t = self._t
        if not self._started:
            return 3, 'no cell voltage received yet: estimate is the prior'
        if t - self._t_data > self.config.stale_after_s:
            return 2, f'no cell voltage for {t - self._t_data:.1f} s: predicting open loop'
        used = [b for c, b in enumerate(self._cells) if self._use_v[c]] + [
            b for wi, b in enumerate(self._thermal) if self._use_ts[wi]] + (
            [self._par] if self._use_ibus and all(self._use_ibw) else [])
        # an excluded channel's block runs open loop on purpose: reported as excluded
        stale = [b.name for b in used if t - b.t_meas > self.config.stale_after_s]
        if stale:
            shown = ', '.join(stale[:4]) + (' ...' if len(stale) > 4 else '')
            return 2, f'{len(stale)} blocks without measurements: {shown}'
        recent = [r for r in self.resets if t - r.t_s <= self.config.reset_warn_s]
        if recent:
            r = recent[-1]
            return 1, f'{len(recent)} reset(s) in {self.config.reset_warn_s:g} s; last ' \
                      f'{r.block} at {r.t_s:.1f} s: {r.reason}'
        if self._excluded:
            return 1, 'excluded channels: ' + ', '.join(self._excluded)
        return 0, 'ok'

    # ----------------------------------------------------------- diagnosis
    def apply_diagnosis(self, status: int, candidates: Sequence) -> str:
        """Re-initialise the parameters a diagnosis names (or stops naming: back to the
        nominal prior) and exclude the channels it blames; returns what changed.
        A repeated diagnosis with the same prior (within a quarter sigma) changes nothing,
        so the filter keeps what it learned. ValueError (nothing changed) for a bad one."""
        new = prior_from_diagnosis(status, candidates, self._vbus_hat, self.nominal)
        old = self._prior
        changes: List[str] = []
        self._apply_scalar(self._par, old.parasitic, new.parasitic, self.nominal.parasitic,
                           'parasitic current', 'A', changes)
        for wi, wh in enumerate(WHEELS):
            self._apply_scalar(self._fric[wi], old.friction[wi], new.friction[wi],
                               self.nominal.friction, f'friction {wh}', '', changes)
        for c in range(NC):
            pr = self._changed(old.capacity[c], new.capacity[c], self.nominal.capacity[c])
            if pr is not None:
                self._reinit_capacity(c, pr)
                changes.append(f'capacity cell_{c + 1:02d} -> {pr.mean:.3f} +- {pr.std:.3f}'
                               + (' (nominal)' if new.capacity[c] is None else ''))
        eta = np.array(new.driver_efficiency) * self.params.controller_efficiency
        if not np.array_equal(eta, self._eta):
            changes.append(f'controller efficiency -> {np.round(eta, 3).tolist()}')
            self._eta = eta
            self._eta_list = eta.tolist()
        if new.excluded_channels != self._excluded:
            changes.append('excluded channels -> ' + (', '.join(new.excluded_channels)
                                                       or 'none'))
            self._set_excluded(new.excluded_channels)
        if new.ignored:
            changes.append('not estimated: ' + ', '.join(new.ignored))
        self._prior = new
        return '; '.join(changes) if changes else 'no change'

    @staticmethod
    def _changed(old: Optional[Prior], new: Optional[Prior], nominal: Prior) -> Optional[Prior]:
        """The prior to re-initialise to, or None for no change."""
        if new is None:
            return nominal if old is not None else None
        if old is None:
            return new
        if abs(new.mean - old.mean) > 0.25 * max(new.std, 1e-12) or \
                abs(new.std - old.std) > 0.25 * max(old.std, 1e-12):
            return new
        return None

    def _apply_scalar(self, b: _Block, old, new, nominal, label, unit, changes) -> None:
        pr = self._changed(old, new, nominal)
        if pr is not None:
            b.set([pr.mean], [[pr.std ** 2]])
            changes.append(f'{label} -> {pr.mean:.4g} +- {pr.std:.3g}{" " + unit if unit else ""}'
                           + (' (nominal)' if new is None else ''))

    def _reinit_capacity(self, c: int, pr: Prior) -> None:
        """Capacity factor to the prior, the cell's SOC (and its std) kept."""
        b, k = self._cells[c], self._k
        x, P = b.ukf.x, b.ukf.P
        f = min(max(float(x[3]), 0.05), 1.95)
        cmax = f * k[1]
        soc = (cmax - f * k[0] + float(x[0])) / cmax
        J = np.array([1.0 / cmax, -float(x[0]) / (f * cmax)])
        Pqf = P[np.ix_([0, 3], [0, 3])]
        soc_std = math.sqrt(max(float(J @ Pqf @ J), 0.0))
        qcp, qcs, pcp, pcs = float(x[1]), float(x[2]), float(P[1, 1]), float(P[2, 2])
        self._set_cell(b, c, soc, soc_std, 0.0, pr.mean, pr.std)
        b.ukf.x[1], b.ukf.x[2] = qcp, qcs
        b.ukf.P[1, 1], b.ukf.P[2, 2] = pcp, pcs

    def _set_excluded(self, channels: Tuple[str, ...]) -> None:
        ex = set(channels)
        self._excluded = tuple(ch for ch in ESTIMATOR_CHANNELS if ch in ex)
        self._use_ibus = 'bus_current' not in ex
        self._use_gyro = 'gyro_z' not in ex
        for wi, wh in enumerate(WHEELS):
            self._use_ibw[wi] = f'motor_current_{wh}' not in ex
            self._use_ts[wi] = f'motor_temperature_{wh}' not in ex
            self._use_w[wi] = f'wheel_speed_{wh}' not in ex
        for c in range(NC):
            self._use_v[c] = f'cell_voltage_{c + 1:02d}' not in ex
            self._use_tc[c] = f'cell_temperature_{c + 1:02d}' not in ex
