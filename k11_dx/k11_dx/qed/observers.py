"""Residual generators: r = y - y_hat, each driven by measured quantities so that one
fault does not mask another.

* ``bus_balance``: bus current minus the sum of the motor (battery-side) currents. The
  model's bus is exactly the controllers plus the parasitic draw (kernels.battery_step),
  so this is the parasitic current plus noise.
* ``pack_v_motor`` / ``pack_v_bus``: measured pack voltage (a trimmed mean of each
  string's cells, robust to one faulty cell channel) minus a k11_core battery observer
  (``kernels.battery_step`` on a private state) driven by the sum of the motor currents
  / by the measured bus current. A real extra draw lowers the first; a bus-current
  sensor fault moves the second.
* ``<q>_L`` / ``<q>_R`` for q in current, speed, encoder, motor temperature: back minus
  front wheel of one side. Mates get the same command and have the same dynamics
  (skid steer), so the difference is noise unless one of them is faulty; the sign says
  which (+: the back wheel reads high).
* ``cell_voltage_k`` / ``cell_temperature_k``: each cell against the median of its
  string (series cells carry one current).
* ``gyro_x``, ``gyro_y``, ``accel_z``, ``mag_z``, ``mag_h``, ``gps_altitude``: against
  the values eqs. 31, 34-40 give for planar motion.
"""
from __future__ import annotations

import math
from typing import Dict, List, Tuple

import numpy as np

from k11_core.faults import CELLS_PER_STRING, N_CELLS
from k11_core.rover import RoverParameters
from k11_core.rover import kernels as K
from k11_core.rover import layout as LY
from k11_core.rover.model import initial_state

SIDES = ('L', 'R')
FRONT = (0, 1)   # FL, FR
BACK = (2, 3)    # BL, BR


def residual_names() -> Tuple[str, ...]:
    names: List[str] = ['bus_balance', 'pack_v_motor', 'pack_v_bus']
    for q in ('current', 'speed', 'encoder', 'motor_temp'):
        names += [f'{q}_{s}' for s in SIDES]
    names += [f'cell_voltage_{k + 1:02d}' for k in range(N_CELLS)]
    names += [f'cell_temperature_{k + 1:02d}' for k in range(N_CELLS)]
    names += ['gyro_x', 'gyro_y', 'accel_z', 'mag_z', 'mag_h', 'gps_altitude']
    return tuple(names)


NAMES = residual_names()
INDEX: Dict[str, int] = {n: i for i, n in enumerate(NAMES)}
N_RES = len(NAMES)
I_BAL, I_VM, I_VB = 0, 1, 2
I_CUR = INDEX['current_L']
I_SPD = INDEX['speed_L']
I_ENC = INDEX['encoder_L']
I_TMP = INDEX['motor_temp_L']
I_CV = INDEX['cell_voltage_01']
I_CT = INDEX['cell_temperature_01']
I_GX = INDEX['gyro_x']
I_ALT = INDEX['gps_altitude']
STATEFUL = (I_VM, I_VB)


def noise_sigmas(p: RoverParameters) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(sigma of each residual per sample from the sensor noise model, correlation
    length in samples: the GPS altitude is held at 1 Hz, slow noise sigma that window
    means keep: the battery observers' filtered input noise)."""
    def q(s: float, r: float) -> float:
        return math.sqrt(s * s + r * r / 12.0)  # noise plus quantisation

    s_bus = q(p.noise_bus_current_a, p.res_bus_current_a)
    s_mot = q(p.noise_motor_current_a, p.res_motor_current_a)
    s_v = q(p.noise_cell_voltage_v, p.res_cell_voltage_v)
    sig = np.zeros(N_RES)
    sig[I_BAL] = math.sqrt(s_bus ** 2 + 4 * s_mot ** 2)
    # trimmed mean of 10 of 12 cells per string, times 12, two strings
    sig[I_VM] = sig[I_VB] = 12.0 * s_v * math.sqrt(2.0 / 10.0) * 1.1
    sig[I_CUR:I_CUR + 2] = math.sqrt(2) * s_mot
    sig[I_SPD:I_SPD + 2] = math.sqrt(2) * q(p.noise_wheel_speed_rad_s, p.res_wheel_speed_rad_s)
    sig[I_ENC:I_ENC + 2] = 1.0  # counts: floor() of two exact positions
    sig[I_TMP:I_TMP + 2] = math.sqrt(2) * q(p.noise_motor_temp_degc, p.res_motor_temp_degc)
    sig[I_CV:I_CV + N_CELLS] = s_v * 1.1
    sig[I_CT:I_CT + N_CELLS] = q(p.noise_cell_temp_degc, p.res_cell_temp_degc) * 1.1
    sig[I_GX:I_GX + 2] = q(p.noise_gyro_rad_s, p.res_gyro_rad_s)
    sig[I_GX + 2] = q(p.noise_accel_m_s2, p.res_accel_m_s2)
    sig[I_GX + 3] = sig[I_GX + 4] = q(p.noise_mag_ut, p.res_mag_ut)
    sig[I_ALT] = q(p.noise_gps_alt_m, p.res_gps_alt_m)
    corr = np.ones(N_RES)
    colored = np.zeros(N_RES)
    # the battery observers low-pass their noisy input current through the two RC pairs
    # (tau 1 s, 12.6 s): a slow voltage noise that window averages keep; each string
    # carries half the current, the 24-cell sum sees 12 x the full current's effect
    dt = 1.0 / p.rate_bus_current_hz
    t_cp, t_s = p.cell_rcp0_ohm * p.cell_ccp_f, p.cell_rs_ohm * p.cell_cs_f
    for i, s_in in ((I_VM, 2.0 * s_mot), (I_VB, s_bus)):
        colored[i] = 12.0 * s_in * (p.cell_rcp0_ohm * math.sqrt(dt / (2 * t_cp))
                                    + p.cell_rs_ohm * math.sqrt(dt / (2 * t_s)))
    corr[I_ALT] = max(1.0, round(p.rate_gyro_hz / p.rate_gps_alt_hz))
    return sig, corr, colored


class BatteryObserver:
    """Two copies of the k11_core pack (``kernels.battery_step``), one driven by the
    summed motor currents, one by the bus current, as a current source on the bus."""

    def __init__(self, p: RoverParameters) -> None:
        self._pv = LY.param_vector(p)
        self._eff = np.zeros(LY.NE)
        K.eval_faults(np.zeros((0, LY.NFC)), 0.0, self._pv, self._eff)
        self._bk = np.zeros(K.NBK)
        self._led = np.zeros(LY.NL)
        self._x = [None, None]
        self._ipl0 = float(self._eff[LY.E_IPL])

    @property
    def started(self) -> bool:
        return self._x[0] is not None

    def start(self, mean_cell_v: float) -> None:
        """Pack at rest at the SOC whose rest voltage is the measured mean cell voltage."""
        lo, hi = 0.0, 1.0
        ft = np.zeros((0, LY.NFC))
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            v = initial_state(self._pv, ft, mid)[LY.S_VCELL]
            lo, hi = (mid, hi) if v < mean_cell_v else (lo, mid)
        x = initial_state(self._pv, ft, 0.5 * (lo + hi))
        self._x = [x, x.copy()]

    def step(self, currents_a: Tuple[float, float], dt_s: float) -> np.ndarray:
        """Advance both copies by dt with the given total currents; their pack voltages
        (sum of the 24 cells over 2: two strings in parallel, V)."""
        out = np.empty(2)
        for j in range(2):
            x = self._x[j]
            self._eff[LY.E_IPL] = currents_a[j]
            K.battery_step(x, self._pv, self._eff, dt_s, 0.0, self._bk, self._led)
            out[j] = x[LY.S_VCELL:LY.S_VCELL + N_CELLS].sum()
        self._eff[LY.E_IPL] = self._ipl0
        return out


class Observers:
    """Turns one reading into the residual vector (NaN where an input is missing)."""

    def __init__(self, p: RoverParameters) -> None:
        self.p = p
        self.battery = BatteryObserver(p)
        self._mh = p.mag_field_ut * math.cos(p.mag_inclination_rad)
        self._mz = p.mag_field_ut * math.sin(p.mag_inclination_rad)

    @staticmethod
    def pack_voltage(cells: np.ndarray) -> float:
        """Sum over both strings of 12 x the trimmed mean (middle 10) of the string."""
        srt = np.sort(cells.reshape(2, CELLS_PER_STRING), axis=1)
        return float(1.2 * srt[:, 1:-1].sum())

    def residuals(self, r, dt_s: float) -> np.ndarray:
        out = np.empty(N_RES)
        ibus = float(r.bus_current_a)
        imot = r.motor_current_a
        isum = float(imot[0] + imot[1] + imot[2] + imot[3])
        out[I_BAL] = ibus - isum
        # cells: one sort gives the string medians and the trimmed means
        both = np.concatenate((r.cell_voltage_v, r.cell_temperature_degc))
        blk = both.reshape(4, CELLS_PER_STRING)
        srt = np.sort(blk, axis=1)
        med = 0.5 * (srt[:, 5] + srt[:, 6])
        out[I_CV:I_CV + 2 * N_CELLS] = (blk - med[:, None]).ravel()
        out[I_VM] = out[I_VB] = np.nan
        if np.isfinite(srt[:2, -1]).all():
            vmeas = float(1.2 * srt[:2, 1:-1].sum())   # 12 x mean of the middle 10
            if not self.battery.started:
                self.battery.start(float(0.5 * (med[0] + med[1])))
            fin_m, fin_b = math.isfinite(isum), math.isfinite(ibus)
            drive_m = isum if fin_m else (ibus if fin_b else 0.0)
            drive_b = ibus if fin_b else drive_m
            vhat = self.battery.step((drive_m, drive_b), dt_s)
            if fin_m:
                out[I_VM] = vmeas - vhat[0]
            if fin_b:
                out[I_VB] = vmeas - vhat[1]
        elif self.battery.started:
            fallback = ibus if math.isfinite(ibus) else (isum if math.isfinite(isum) else 0.0)
            self.battery.step((fallback, fallback), dt_s)
        for k, a in ((I_CUR, imot), (I_SPD, r.wheel_speed_rad_s), (I_ENC, r.encoder_counts),
                     (I_TMP, r.motor_temperature_degc)):
            out[k:k + 2] = a[2:] - a[:2]
        g = r.gyro_rad_s
        m = r.mag_ut
        out[I_GX] = g[0]
        out[I_GX + 1] = g[1]
        out[I_GX + 2] = r.accel_m_s2[2] - self.p.gravity_m_s2
        out[I_GX + 3] = m[2] - self._mz
        out[I_GX + 4] = math.hypot(m[0], m[1]) - self._mh
        out[I_ALT] = r.gps_altitude_m - self.p.gps_origin_alt_m
        return out
