"""Scenario files (YAML): initial conditions, faults and the reference drive.

Example (``data/scenarios/parasitic_load.yaml``)::

    name: parasitic_load
    description: 0.1 A parasitic load, abrupt at 50 s (paper 8.1)
    seed: 1
    initial_soc: 0.57          # optional, default RoverParameters.nominal_initial_soc
    duration_s: 18000
    sensor_rate_hz: 20.0
    cruise_speed_m_s: 0.5      # reference straight-line drive (all wheels u_v / r_w)
    locomotion: proportional   # or friction_robust (paper eqs. 52-55)
    parameters: {}             # RoverParameters overrides
    stop_on: [battery_eod]
    faults:
      - {fault_id: parasitic_load, magnitude: 0.1, onset_time_s: 50.0}

Every key is checked; an unknown key or a bad value raises ValueError naming it.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from ..faults import WHEELS, FaultInjection, Progression
from .model import stop_mask
from .params import RoverParameters

_TOP_KEYS = {'name', 'description', 'seed', 'initial_soc', 'duration_s', 'sensor_rate_hz',
             'cruise_speed_m_s', 'locomotion', 'parameters', 'faults', 'stop_on', 'mission',
             'notes'}
_FAULT_KEYS = {'fault_id', 'magnitude', 'onset_time_s', 'progression', 'growth_rate_per_s'}
LOCOMOTION = ('proportional', 'friction_robust')


@dataclass(frozen=True)
class Scenario:
    name: str
    seed: int
    initial_soc: float
    duration_s: float
    faults: List[FaultInjection] = field(default_factory=list)
    parameters: RoverParameters = field(default_factory=RoverParameters.default)
    cruise_speed_m_s: float = 0.5
    sensor_rate_hz: float = 20.0
    locomotion: str = 'proportional'
    stop_on: Tuple[str, ...] = ('battery_eod',)
    description: str = ''
    mission: str = ''
    notes: str = ''
    source_path: str = ''

    def make_simulator(self):
        from .simulator import Simulator
        return Simulator(self.parameters, seed=self.seed, initial_soc=self.initial_soc,
                         sensor_rate_hz=self.sensor_rate_hz, faults=self.faults)

    def wheel_command(self, t_s: float = math.inf, speed_m_s: Optional[float] = None) -> np.ndarray:
        """Reference straight-line command at time t_s (friction-robust weights use the
        friction multipliers in force at t_s)."""
        speed = self.cruise_speed_m_s if speed_m_s is None else speed_m_s
        mu = friction_in_force(self.parameters, self.faults, t_s)
        return straight_command(self.parameters, speed, mu, self.locomotion == 'friction_robust')


def friction_in_force(p: RoverParameters, faults: Sequence[FaultInjection], t_s: float) -> np.ndarray:
    """Axle viscous friction mu_f of each wheel at t_s (N m s/rad)."""
    mu = np.full(4, p.axle_viscous_friction_nms)
    for f in faults:
        fid = f.parsed
        if fid.mode.mode == 'motor_friction':
            v = f.value_at(t_s)
            if v is not None:
                mu[fid.wheel_index] *= v
    return mu


def straight_command(p: RoverParameters, speed_m_s: float, mu_f=None,
                     friction_robust: bool = False) -> np.ndarray:
    """All wheels at u_v / r_w (eqs. 46-51 with e_theta = 0); with ``friction_robust`` the
    front/back wheels of each side are reweighted by eqs. 52-55 (side mean kept)."""
    u = speed_m_s / p.wheel_radius_m
    cmd = np.full(4, u)
    if friction_robust:
        mu = np.full(4, p.axle_viscous_friction_nms) if mu_f is None else np.asarray(mu_f, float)
        fl, fr, bl, br = mu
        cmd = np.array([u * 2.0 / (1.0 + (1.0 + fl) / (1.0 + bl)),     # eq. 52
                        u * 2.0 / (1.0 + (1.0 + fr) / (1.0 + br)),     # eq. 53
                        u * 2.0 / (1.0 + (1.0 + bl) / (1.0 + fl)),     # eq. 54
                        u * 2.0 / (1.0 + (1.0 + br) / (1.0 + fr))])    # eq. 55
    return cmd


def _num(key: str, value: Any, lo: float = -math.inf, hi: float = math.inf,
         lo_open: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"scenario key '{key}': expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < lo or v > hi or (lo_open and v == lo):
        raise ValueError(f"scenario key '{key}': value {value!r} out of range")
    return v


def _fault(k: int, item: Any) -> FaultInjection:
    where = f'faults[{k}]'
    if not isinstance(item, Mapping):
        raise ValueError(f"scenario key '{where}': expected a mapping, got {item!r}")
    for key in item:
        if key not in _FAULT_KEYS:
            raise ValueError(f"scenario key '{where}.{key}': unknown key; expected one of "
                             + ', '.join(sorted(_FAULT_KEYS)))
    if 'fault_id' not in item:
        raise ValueError(f"scenario key '{where}.fault_id': missing")
    prog = item.get('progression', 0)
    if isinstance(prog, str):
        names = {'abrupt': Progression.ABRUPT, 'progressive': Progression.PROGRESSIVE}
        if prog.lower() not in names:
            raise ValueError(f"scenario key '{where}.progression': expected abrupt or progressive, "
                             f'got {prog!r}')
        prog = names[prog.lower()]
    try:
        return FaultInjection.checked(str(item['fault_id']), item.get('magnitude', 0.0),
                                      item.get('onset_time_s', 0.0), prog,
                                      item.get('growth_rate_per_s', 0.0))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"scenario key '{where}': {exc}") from exc


def scenario_from_mapping(data: Mapping[str, Any], source_path: str = '') -> Scenario:
    if not isinstance(data, Mapping):
        raise ValueError('scenario must be a mapping at the top level')
    for key in data:
        if key not in _TOP_KEYS:
            raise ValueError(f"scenario key '{key}': unknown; expected one of "
                             + ', '.join(sorted(_TOP_KEYS)))
    name = data.get('name', os.path.splitext(os.path.basename(source_path))[0] or 'scenario')
    if not isinstance(name, str) or not name:
        raise ValueError(f"scenario key 'name': expected a non-empty string, got {name!r}")
    params_map = data.get('parameters') or {}
    if not isinstance(params_map, Mapping):
        raise ValueError("scenario key 'parameters': expected a mapping")
    try:
        params = RoverParameters.from_mapping(params_map)
    except ValueError as exc:
        raise ValueError(f"scenario key 'parameters': {exc}") from exc
    seed = data.get('seed', 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"scenario key 'seed': expected a non-negative integer, got {seed!r}")
    soc = _num('initial_soc', data.get('initial_soc', params.nominal_initial_soc), 0.0, 1.0)
    duration = _num('duration_s', data.get('duration_s', 3600.0), 0.0, lo_open=True)
    rate = _num('sensor_rate_hz', data.get('sensor_rate_hz', 20.0), 0.0, 1000.0, lo_open=True)
    speed = _num('cruise_speed_m_s', data.get('cruise_speed_m_s', 0.5),
                 -params.max_wheel_speed_rad_s * params.wheel_radius_m,
                 params.max_wheel_speed_rad_s * params.wheel_radius_m)
    loco = data.get('locomotion', 'proportional')
    if loco not in LOCOMOTION:
        raise ValueError(f"scenario key 'locomotion': expected one of {LOCOMOTION}, got {loco!r}")
    faults_raw = data.get('faults') or []
    if not isinstance(faults_raw, list):
        raise ValueError("scenario key 'faults': expected a list")
    faults = [_fault(k, item) for k, item in enumerate(faults_raw)]
    stop_raw = data.get('stop_on', ['battery_eod'])
    if isinstance(stop_raw, str):
        stop_raw = [stop_raw]
    if not isinstance(stop_raw, list) or not all(isinstance(s, str) for s in stop_raw):
        raise ValueError("scenario key 'stop_on': expected a list of event names")
    try:
        stop_mask(stop_raw)
    except ValueError as exc:
        raise ValueError(f"scenario key 'stop_on': {exc}") from exc
    text = {}
    for key in ('description', 'mission', 'notes'):
        val = data.get(key, '')
        if not isinstance(val, str):
            raise ValueError(f"scenario key '{key}': expected a string, got {val!r}")
        text[key] = val
    return Scenario(name=name, seed=seed, initial_soc=soc, duration_s=duration, faults=faults,
                    parameters=params, cruise_speed_m_s=speed, sensor_rate_hz=rate,
                    locomotion=loco, stop_on=tuple(stop_raw), source_path=source_path, **text)


def load_scenario(path: str) -> Scenario:
    """Read and validate a scenario YAML file (a bare name looks in data/scenarios/)."""
    import yaml

    if not os.path.exists(path) and os.sep not in path and not path.endswith('.yaml'):
        path = os.path.join(scenario_dir(), path + '.yaml')
    with open(path, 'r', encoding='utf-8') as fh:
        try:
            data = yaml.safe_load(fh)
        except yaml.YAMLError as exc:
            raise ValueError(f'{path}: not valid YAML: {exc}') from exc
    try:
        return scenario_from_mapping(data if data is not None else {}, source_path=path)
    except ValueError as exc:
        raise ValueError(f'{path}: {exc}') from exc


def scenario_dir() -> str:
    return os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'data',
                        'scenarios')


__all__ = ['Scenario', 'load_scenario', 'scenario_from_mapping', 'straight_command',
           'friction_in_force', 'scenario_dir', 'WHEELS']
