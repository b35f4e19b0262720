"""The campaign file: what a validation campaign runs (ROS-free).

A campaign file is YAML, read strictly (``k11_core.yamlfile``: duplicate keys, bad
UTF-8, an empty file refused) and validated here; every problem is one ``CampaignError``
line naming the file and the key (``campaign 'c.yaml': key 'generator.modes.x': ...``).
The format, with an example, is in the package README; ``config/example_campaign.yaml`` is
a complete file. The top-level keys:

* ``name`` (letters, digits, ``_``, ``-``), ``seed`` (integer in [0, 2^63)), ``scenarios``
  (how many, 1 to 1,000,000), ``mission`` (``default``: the reference mission, or a
  path; relative paths are relative to the campaign file), ``description`` (optional);
* ``generator``: the scenario generator over the fault catalogue (``GeneratorSpec``:
  modes and targets, magnitude ranges, onset distribution, abrupt or progressive, single
  and double faults, nominal share, durations, the scenario keys every scenario takes);
* ``configurations``: the configurations to compare (``Configuration``: a name, the
  DX/PX/DM choice, the control law and the RunSpec fields a configuration may set);
* ``run`` (optional): the per-run limits every pair gets (``wall_timeout_s``,
  ``hang_timeout_s``, ``startup_timeout_s``: RunSpec fields).

Rules:

* Modes are named by their catalogue name (``k11_core.fault_modes.FAULT_MODES``);
  targets by the catalogue's (wheels, ``cell_NN``, sensor channels), default every
  target. A magnitude range ``[lo, hi]`` must lie inside the mode's allowed range
  (default: its typical range); a mode without a magnitude takes none.
* Everything the generator draws depends on the canonical content only: modes and targets
  are taken in catalogue order whatever the file's order, so two files that say the same
  thing give the same scenarios and the same campaign id (:attr:`Campaign.campaign_id`,
  the SHA-256 of :meth:`Campaign.canonical_json`).
* A configuration maps to a ``k11_runner.RunSpec`` (:func:`run_spec`); the mapping is
  checked when the file is read (a bad choice is refused naming the key).
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import re
from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

from k11_core.fault_modes import FAULT_MODES, FaultMode
from k11_core.faults import MAX_TIME_S
from k11_core.yamlfile import YamlFileError, load_mapping, one_line

_NAME = re.compile(r'^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$')
MAX_SCENARIOS = 1_000_000
ONSET_DISTRIBUTIONS = ('uniform', 'exponential')
MAGNITUDE_SCALES = ('linear', 'log')
CONTROLLERS = ('auto', 'proportional', 'friction_robust')
OUR_DX = {'qed': ('k11_dx', 'qed_node'), 'mmae': ('k11_dx', 'mmae_node')}
"""Our diagnosers by name (the name their Diagnosis messages carry)."""
OUR_PX = ('k11_px', 'px_node')
OUR_DM = ('k11_dm', 'dm_node')
LOOP_DX = ('qed',)
"""The loop graph's own diagnoser (k11_bringup loop.launch.yaml)."""
SCENARIO_KEYS = ('initial_soc', 'sensor_rate_hz', 'cruise_speed_m_s', 'locomotion',
                 'parameters', 'stop_on')
"""Scenario-file keys the generator's ``scenario`` mapping may set for every scenario."""
CONFIG_RUN_FIELDS = ('lc_diagnosers', 'oracle_delay_s', 'no_sync', 'max_real_time_factor',
                     'speed_m_s')
"""RunSpec fields a configuration may set besides dx, px, dm and controller."""
RUN_LIMIT_FIELDS = ('wall_timeout_s', 'hang_timeout_s', 'startup_timeout_s')
DEFAULT_RUN_LIMITS = {'wall_timeout_s': 3600.0, 'hang_timeout_s': 60.0,
                      'startup_timeout_s': 300.0}


class CampaignError(ValueError):
    """A campaign file that cannot be used: one line naming the file and the key."""

    def __str__(self) -> str:
        return one_line(super().__str__())


class _Bad(ValueError):
    """A bad key while validating (the message starts with the key)."""


def _bad(key: str, text: str) -> _Bad:
    return _Bad(f"key '{key}': {text}")


# -- small checkers ---------------------------------------------------------------------
def _mapping(key: str, value: Any, allowed: Sequence[str], required: Sequence[str] = ()
             ) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise _bad(key, f'expected a mapping, got {value!r}')
    for k in value:
        if k not in allowed:
            raise _bad(f'{key}.{k}' if key else str(k),
                       'unknown key; expected one of ' + ', '.join(allowed))
    for k in required:
        if k not in value:
            raise _bad(f'{key}.{k}' if key else k, 'missing')
    return value


def _number(key: str, value: Any, lo: float = -math.inf, hi: float = math.inf,
            lo_open: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _bad(key, f'expected a number, got {value!r}')
    v = float(value)
    if math.isnan(v) or v < lo or v > hi or (lo_open and v == lo) or math.isinf(v):
        low = '(' if lo_open else '['
        raise _bad(key, f'{value!r} outside {low}{lo:g}, {hi:g}]')
    return v


def _integer(key: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise _bad(key, f'expected an integer, got {value!r}')
    if not lo <= value <= hi:
        raise _bad(key, f'{value} outside [{lo}, {hi}]')
    return value


def _share(key: str, value: Any) -> float:
    return _number(key, value, 0.0, 1.0)


def _range(key: str, value: Any, lo: float, hi: float, positive: bool = False
           ) -> Tuple[float, float]:
    """[a, b] with lo <= a <= b <= hi (a number x is [x, x])."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [value, value]
    if not isinstance(value, list) or len(value) != 2:
        raise _bad(key, f'expected [low, high] (or one number), got {value!r}')
    a = _number(f'{key}[0]', value[0], lo, hi, lo_open=positive)
    b = _number(f'{key}[1]', value[1], lo, hi, lo_open=positive)
    if b < a:
        raise _bad(key, f'low {a:g} above high {b:g}')
    return (a, b)


def _string(key: str, value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise _bad(key, f'expected a non-empty string, got {value!r}')
    return value


# -- the generator ----------------------------------------------------------------------
@dataclass(frozen=True)
class ModeSpec:
    """One fault mode the generator draws from: its targets (catalogue order), the
    magnitude range (in the mode's unit; (0, 0) for a mode without a magnitude), the
    scale magnitudes are drawn on, and its weight among the modes."""

    mode: str
    targets: Tuple[str, ...]
    magnitude: Tuple[float, float]
    scale: str = 'linear'
    weight: float = 1.0

    @property
    def catalogue(self) -> FaultMode:
        return FAULT_MODES[self.mode]

    def fault_ids(self) -> List[str]:
        return [self.mode if not t else f'{self.mode}:{t}' for t in self.targets]

    def to_data(self) -> Dict[str, Any]:
        return {'mode': self.mode, 'targets': list(self.targets),
                'magnitude': list(self.magnitude), 'scale': self.scale, 'weight': self.weight}


@dataclass(frozen=True)
class OnsetSpec:
    """When the (first) fault starts, s of simulated time: ``uniform`` over ``range_s``,
    or ``exponential`` with ``mean_s`` truncated to ``range_s``."""

    distribution: str
    range_s: Tuple[float, float]
    mean_s: float = math.nan

    def to_data(self) -> Dict[str, Any]:
        data: Dict[str, Any] = {'distribution': self.distribution, 'range_s': list(self.range_s)}
        if self.distribution == 'exponential':
            data['mean_s'] = self.mean_s
        return data


@dataclass(frozen=True)
class GeneratorSpec:
    """How scenario i is drawn (``generator.draw_scenario``)."""

    modes: Tuple[ModeSpec, ...]
    duration_s: Tuple[float, float]
    onset: OnsetSpec
    nominal_share: float = 0.0
    double_share: float = 0.0
    """Of the fault scenarios, the share with two faults (two distinct fault ids)."""
    progressive_share: float = 0.0
    """Of the faults with a magnitude, the share injected progressively."""
    growth_time_s: Tuple[float, float] = (60.0, 600.0)
    """A progressive fault reaches its magnitude this long after its onset."""
    second_onset_after_s: Tuple[float, float] = (0.0, 300.0)
    """A double fault's second onset, after the first's."""
    scenario: Dict[str, Any] = field(default_factory=dict)
    """Scenario-file keys every scenario takes (SCENARIO_KEYS)."""

    def to_data(self) -> Dict[str, Any]:
        return {'modes': [m.to_data() for m in self.modes], 'duration_s': list(self.duration_s),
                'onset': self.onset.to_data(), 'nominal_share': self.nominal_share,
                'double_share': self.double_share, 'progressive_share': self.progressive_share,
                'growth_time_s': list(self.growth_time_s),
                'second_onset_after_s': list(self.second_onset_after_s),
                'scenario': self.scenario}


_GEN_KEYS = ('modes', 'duration_s', 'onset', 'nominal_share', 'double_share',
             'progressive_share', 'growth_time_s', 'second_onset_after_s', 'scenario')
_MODE_KEYS = ('targets', 'magnitude', 'scale', 'weight')


def _mode(key: str, name: Any, value: Any) -> ModeSpec:
    where = f'{key}.{name}'
    if name not in FAULT_MODES:
        raise _bad(where, 'not a fault mode of the catalogue; known: '
                   + ', '.join(FAULT_MODES))
    mode = FAULT_MODES[name]
    data = _mapping(where, value if value is not None else {}, _MODE_KEYS)
    known = mode.targets()
    targets = data.get('targets', 'all')
    if targets == 'all':
        chosen = known
    else:
        if not isinstance(targets, list) or not targets:
            raise _bad(f'{where}.targets', f"expected 'all' or a non-empty list, got {targets!r}")
        for t in targets:
            if t not in known or t == '':
                shown = ', '.join(x for x in known[:8] if x) or 'none (the mode takes no target)'
                raise _bad(f'{where}.targets', f'unknown target {t!r} of {name}; expected '
                           f'one of {shown}{", ..." if len(known) > 8 else ""}')
        if len(set(targets)) != len(targets):
            raise _bad(f'{where}.targets', 'a target is named twice')
        chosen = [t for t in known if t in targets]   # catalogue order
    lo, hi = mode.allowed_range
    if mode.has_magnitude:
        default = list(mode.typical_range)
        magnitude = _range(f'{where}.magnitude', data.get('magnitude', default), lo, hi)
    else:
        if 'magnitude' in data:
            raise _bad(f'{where}.magnitude', f'{name} has no magnitude')
        magnitude = (0.0, 0.0)
    scale = data.get('scale', 'linear')
    if scale not in MAGNITUDE_SCALES:
        raise _bad(f'{where}.scale', f'expected one of {", ".join(MAGNITUDE_SCALES)}, got '
                   f'{scale!r}')
    if scale == 'log' and not (mode.has_magnitude and magnitude[0] > 0.0):
        raise _bad(f'{where}.scale', 'log needs a magnitude range above 0')
    weight = _number(f'{where}.weight', data.get('weight', 1.0), 0.0, 1e6, lo_open=True)
    return ModeSpec(name, tuple(chosen), magnitude, scale, weight)


def _onset(key: str, value: Any) -> OnsetSpec:
    data = _mapping(key, value, ('distribution', 'range_s', 'mean_s'), ('range_s',))
    dist = data.get('distribution', 'uniform')
    if dist not in ONSET_DISTRIBUTIONS:
        raise _bad(f'{key}.distribution', f'expected one of {", ".join(ONSET_DISTRIBUTIONS)}, '
                   f'got {dist!r}')
    rng = _range(f'{key}.range_s', data['range_s'], 0.0, MAX_TIME_S)
    if dist == 'exponential':
        if 'mean_s' not in data:
            raise _bad(f'{key}.mean_s', 'missing (the exponential distribution needs it)')
        mean = _number(f'{key}.mean_s', data['mean_s'], 0.0, MAX_TIME_S, lo_open=True)
        return OnsetSpec(dist, rng, mean)
    if 'mean_s' in data:
        raise _bad(f'{key}.mean_s', 'only the exponential distribution takes it')
    return OnsetSpec(dist, rng)


def _generator(value: Any) -> GeneratorSpec:
    key = 'generator'
    data = _mapping(key, value, _GEN_KEYS, ('modes', 'duration_s', 'onset'))
    modes_raw = data['modes']
    if not isinstance(modes_raw, Mapping) or not modes_raw:
        raise _bad(f'{key}.modes', 'expected a mapping of fault mode -> its settings '
                   '(at least one)')
    by_name = {name: _mode(f'{key}.modes', name, v) for name, v in modes_raw.items()}
    modes = tuple(by_name[m] for m in FAULT_MODES if m in by_name)   # catalogue order
    duration = _range(f'{key}.duration_s', data['duration_s'], 0.0, MAX_TIME_S, positive=True)
    onset = _onset(f'{key}.onset', data['onset'])
    second = _range(f'{key}.second_onset_after_s', data.get('second_onset_after_s',
                                                            [0.0, 300.0]), 0.0, MAX_TIME_S)
    if onset.range_s[1] + second[1] >= duration[0]:
        raise _bad(f'{key}.onset.range_s', f'the latest onset ({onset.range_s[1]:g} s, plus '
                   f'{second[1]:g} s for a second fault) must come before the shortest '
                   f'duration ({duration[0]:g} s)')
    growth = _range(f'{key}.growth_time_s', data.get('growth_time_s', [60.0, 600.0]), 0.0,
                    MAX_TIME_S, positive=True)
    shares = {k: _share(f'{key}.{k}', data.get(k, 0.0))
              for k in ('nominal_share', 'double_share', 'progressive_share')}
    if shares['nominal_share'] < 1.0 and shares['double_share'] > 0.0:
        if sum(len(m.targets) for m in modes) < 2:
            raise _bad(f'{key}.double_share', 'double faults need at least two fault ids')
    scenario = dict(_mapping(f'{key}.scenario', data.get('scenario') or {}, SCENARIO_KEYS))
    _check_scenario_keys(scenario, duration)
    return GeneratorSpec(modes, duration, onset, shares['nominal_share'],
                         shares['double_share'], shares['progressive_share'], growth, second,
                         scenario)


def _check_scenario_keys(scenario: Dict[str, Any], duration: Tuple[float, float]) -> None:
    """The scenario keys as the scenario loader checks them (a nominal scenario with them)."""
    from k11_core.rover.scenario import scenario_from_mapping
    try:
        scenario_from_mapping({'name': 'check', 'duration_s': duration[0], **scenario})
    except ValueError as exc:
        text = str(exc)
        match = re.search(r"key '([^']+)'", text)
        raise _bad(f'generator.scenario.{match.group(1) if match else ""}'.rstrip('.'),
                   text) from None


# -- configurations ---------------------------------------------------------------------
NodeChoice = Union[Tuple[str, str], str]


@dataclass(frozen=True)
class Configuration:
    """One configuration compared: its DX/PX/DM choice and its control law.

    ``dx``: our diagnosers by name (``qed``, ``mmae``), third-party ones (a command line,
    or ``[PKG, EXE]``), or none (``()``); ``px``/``dm``: ours (``OUR_PX``/``OUR_DM``), a
    third party's, or None. ``controller``: a RunSpec controller, None = the scenario's
    locomotion. ``run``: the further RunSpec fields it sets (CONFIG_RUN_FIELDS)."""

    name: str
    dx: Tuple[NodeChoice, ...]
    px: Optional[NodeChoice]
    dm: Optional[NodeChoice]
    controller: Optional[str] = None
    run: Dict[str, Any] = field(default_factory=dict)

    def to_data(self) -> Dict[str, Any]:
        def plain(c: Optional[NodeChoice]) -> Any:
            return list(c) if isinstance(c, tuple) else c
        return {'name': self.name, 'dx': [plain(d) for d in self.dx], 'px': plain(self.px),
                'dm': plain(self.dm), 'controller': self.controller, 'run': dict(self.run)}

    @property
    def loop(self) -> bool:
        """Runs on the loop graph: a prognoser, a decision maker and a diagnoser given."""
        return bool(self.dx) and self.px is not None and self.dm is not None


def _choice(key: str, value: Any, ours: Optional[Tuple[str, str]]) -> Optional[NodeChoice]:
    """A role's choice: 'none', 'ours' (px, dm), {command: LINE}, [PKG, EXE]."""
    if value is None or value == 'none':
        return None
    if value == 'ours' and ours is not None:
        return ours
    if isinstance(value, Mapping):
        data = _mapping(key, value, ('command',), ('command',))
        return _string(f'{key}.command', data['command']).strip()
    if (isinstance(value, list) and len(value) == 2 and all(isinstance(v, str) and v.strip()
                                                             and ' ' not in v for v in value)):
        return (value[0], value[1])
    what = "'ours', 'none', " if ours is not None else ''
    raise _bad(key, f'expected {what}{{command: LINE}} or [PKG, EXE], got {value!r}')


def _dx_choices(key: str, value: Any) -> Tuple[NodeChoice, ...]:
    """'none', one diagnoser, or a list of them; each ours by name (OUR_DX), {command:
    LINE} or [PKG, EXE] (a pair alone is written [[PKG, EXE]])."""
    if value is None or value == 'none':
        return ()
    listed = isinstance(value, list)
    items = value if listed else [value]
    if listed and not items:
        raise _bad(key, "an empty list: write 'none' for no diagnoser")
    out: List[NodeChoice] = []
    for n, item in enumerate(items):
        where = f'{key}[{n}]' if listed else key
        if isinstance(item, str) and item in OUR_DX:
            out.append(OUR_DX[item])
        elif isinstance(item, str):
            raise _bad(where, f"unknown diagnoser {item!r}: ours are {', '.join(OUR_DX)}; a "
                       'third party is {command: LINE} or [PKG, EXE]')
        else:
            choice = _choice(where, item, None)
            if choice is None:
                raise _bad(where, 'none inside a list of diagnosers')
            out.append(choice)
    if len(set(out)) != len(out):
        raise _bad(key, 'a diagnoser is named twice')
    return tuple(out)


_CONFIG_KEYS = ('name', 'dx', 'px', 'dm', 'controller', *CONFIG_RUN_FIELDS)


def _configuration(k: int, value: Any) -> Configuration:
    key = f'configurations[{k}]'
    data = _mapping(key, value, _CONFIG_KEYS, ('name', 'dx', 'px', 'dm'))
    name = data['name']
    if not isinstance(name, str) or not _NAME.match(name):
        raise _bad(f'{key}.name', f'expected letters, digits, _ and - (at most 64), got '
                   f'{name!r}')
    controller = data.get('controller')
    if controller is not None and controller not in CONTROLLERS:
        raise _bad(f'{key}.controller', f'expected one of {", ".join(CONTROLLERS)}, got '
                   f'{controller!r}')
    run = {f: data[f] for f in CONFIG_RUN_FIELDS if f in data}
    config = Configuration(name, _dx_choices(f'{key}.dx', data['dx']),
                           _choice(f'{key}.px', data['px'], OUR_PX),
                           _choice(f'{key}.dm', data['dm'], OUR_DM), controller, run)
    if not (config.dx or config.px or config.dm):
        raise _bad(key, 'a configuration needs a diagnoser, a prognoser or a decision maker')
    _check_run_spec(key, config)
    return config


def _check_run_spec(key: str, config: Configuration) -> None:
    """The configuration as a RunSpec (the RunSpec's own checks), the field named."""
    from k11_runner.spec import SpecError
    try:
        run_spec(config, scenario_file='check.yaml', out='check', domain_id=1)
    except SpecError as exc:
        text = str(exc)
        field_name = next((f for f in (*CONFIG_RUN_FIELDS, 'controller', 'no_sync', 'dx', 'px',
                                       'dm') if text.startswith(f)), '')
        raise _bad(f'{key}.{field_name}' if field_name else key, text) from None


# -- the campaign -----------------------------------------------------------------------
@dataclass(frozen=True)
class Campaign:
    """A validated campaign file."""

    name: str
    seed: int
    scenarios: int
    mission: str
    """'default' (the reference mission) or an absolute path."""
    generator: GeneratorSpec
    configurations: Tuple[Configuration, ...]
    run_limits: Dict[str, float] = field(default_factory=lambda: dict(DEFAULT_RUN_LIMITS))
    description: str = ''
    source_path: str = ''
    engine: str = 'auto'
    """How its pairs run (``ENGINES``)."""

    def engine_for(self, config: Configuration) -> str:
        """The engine a pair of ``config`` runs with: 'auto' is 'inprocess' when every node
        is ours (QED, MMAE, the oracle, our prognoser and decision maker) and nothing of it
        needs the graph (no_sync, a pace), else 'graph'."""
        if self.engine != 'auto':
            return self.engine
        ours = (all(d in OUR_DX.values() for d in config.dx)
                and config.px in (None, OUR_PX) and config.dm in (None, OUR_DM)
                and not config.run.get('no_sync')
                and config.run.get('max_real_time_factor') is None)
        return 'inprocess' if ours else 'graph'

    def canonical_data(self) -> Dict[str, Any]:
        """Everything that decides the campaign's scenarios and runs, as plain data (the
        description and the file's path are not part of it)."""
        return {'name': self.name, 'seed': self.seed, 'scenarios': self.scenarios,
                'mission': self.mission, 'generator': self.generator.to_data(),
                'configurations': [c.to_data() for c in self.configurations],
                'run': dict(sorted(self.run_limits.items()))}

    def canonical_json(self) -> str:
        """:meth:`canonical_data` as JSON, keys sorted, floats as Python writes them."""
        return json.dumps(self.canonical_data(), sort_keys=True, separators=(',', ':'),
                          allow_nan=False)

    @property
    def campaign_id(self) -> str:
        """The first 16 hex digits of the SHA-256 of :meth:`canonical_json`."""
        return hashlib.sha256(self.canonical_json().encode('utf-8')).hexdigest()[:16]

    @property
    def mission_file(self) -> str:
        """The mission file's path ('default': the reference mission's)."""
        if self.mission == 'default':
            from k11_core.mission import REFERENCE_MISSION_PATH
            return REFERENCE_MISSION_PATH
        return self.mission

    def configuration(self, name: str) -> Configuration:
        for c in self.configurations:
            if c.name == name:
                return c
        raise KeyError(f'campaign {self.name!r} has no configuration {name!r}')

    @property
    def configuration_names(self) -> Tuple[str, ...]:
        return tuple(c.name for c in self.configurations)


_TOP_KEYS = ('name', 'description', 'seed', 'scenarios', 'mission', 'generator',
             'configurations', 'run', 'engine')
ENGINES = ('auto', 'graph', 'inprocess')
"""How a campaign's pairs run: 'auto' (the default: in process when every node of the
configuration is ours, else through the graph), or every pair through one engine. Both give
the same records (``k11_inprocess.engine``), so the engine is not part of the campaign's
identity (``canonical_data``); the store's ``engine`` column says which ran each pair."""


def campaign_from_mapping(data: Mapping[str, Any], source_path: str = '') -> Campaign:
    """Validate a campaign mapping; CampaignError (one line naming the key, and the file
    when ``source_path`` is given)."""
    try:
        return _campaign(data, source_path)
    except _Bad as exc:
        where = f"campaign '{source_path}'" if source_path else 'campaign'
        raise CampaignError(f'{where}: {exc}') from None


def _campaign(data: Mapping[str, Any], source_path: str) -> Campaign:
    data = _mapping('', data, _TOP_KEYS,
                    ('name', 'seed', 'scenarios', 'generator', 'configurations'))
    name = data['name']
    if not isinstance(name, str) or not _NAME.match(name):
        raise _bad('name', f'expected letters, digits, _ and - (at most 64), got {name!r}')
    seed = _integer('seed', data['seed'], 0, 2**63 - 1)
    n = _integer('scenarios', data['scenarios'], 1, MAX_SCENARIOS)
    mission = data.get('mission', 'default')
    if mission != 'default':
        mission = _string('mission', mission)
        if not os.path.isabs(mission):
            base = os.path.dirname(os.path.abspath(source_path)) if source_path else os.getcwd()
            mission = os.path.normpath(os.path.join(base, mission))
        from k11_core.mission import load_mission
        try:
            load_mission(mission)
        except (OSError, ValueError) as exc:
            raise _bad('mission', str(exc)) from None
    description = data.get('description', '')
    if not isinstance(description, str):
        raise _bad('description', f'expected a string, got {description!r}')
    generator = _generator(data['generator'])
    raw = data['configurations']
    if not isinstance(raw, list) or not raw:
        raise _bad('configurations', 'expected a non-empty list')
    configs = tuple(_configuration(k, c) for k, c in enumerate(raw))
    names = [c.name for c in configs]
    for k, c in enumerate(names):
        if c in names[:k]:
            raise _bad(f'configurations[{k}].name', f'{c!r} is the name of an earlier one')
    engine = data.get('engine', 'auto')
    if engine not in ENGINES:
        raise _bad('engine', f'expected one of {", ".join(ENGINES)}, got {engine!r}')
    limits = dict(DEFAULT_RUN_LIMITS)
    run = _mapping('run', data.get('run') or {}, RUN_LIMIT_FIELDS)
    for k in RUN_LIMIT_FIELDS:
        if k in run:
            limits[k] = _number(f'run.{k}', run[k], 0.0, 1e7, lo_open=True)
    return Campaign(name, seed, n, mission, generator, configs, limits, description.strip(),
                    source_path, engine)


def load_campaign(path: str) -> Campaign:
    """Read and validate a campaign file; CampaignError, one line naming the file and key."""
    try:
        data = load_mapping(path, 'campaign')
    except YamlFileError as exc:
        raise CampaignError(str(exc)) from None
    return campaign_from_mapping(data, os.path.abspath(path))


# -- a configuration as a run -----------------------------------------------------------
def run_spec(config: Configuration, scenario_file: str, out: str, domain_id: int,
             mission: Optional[str] = None, limits: Optional[Mapping[str, float]] = None,
             quiet: bool = True, engine: str = 'graph') -> Any:
    """The ``k11_runner.RunSpec`` of one pair: ``config`` on the scenario file.

    The loop graph (``loop=True``) when the configuration has a diagnoser, a prognoser and a
    decision maker: the graph's own QED stays when ``dx`` is exactly ``[qed]``, any other
    diagnosers replace it (the first) or are added; a prognoser or decision maker other
    than ours replaces the graph's. Otherwise the bare graph with the roles given (without
    a decision maker the runner plans the exact shortest tour). ``out`` is replaced when
    it exists (a retried run starts afresh). SpecError (one line) on a bad value."""
    from k11_runner.spec import RunSpec
    loop = config.loop
    if loop:
        dx = () if config.dx == tuple(OUR_DX[d] for d in LOOP_DX) else config.dx
        px = None if config.px == OUR_PX else config.px
        dm = None if config.dm == OUR_DM else config.dm
    else:
        dx, px, dm = config.dx, config.px, config.dm
    values: Dict[str, Any] = dict(limits or DEFAULT_RUN_LIMITS)
    values.update(config.run)
    if 'no_sync' in values:
        values['no_sync'] = tuple(values['no_sync'] or ())
    return RunSpec(scenario=scenario_file, loop=loop, mission=mission,
                   controller=config.controller, out=out, force=True, domain_id=domain_id,
                   dx=dx, px=px, dm=dm, quiet=quiet, engine=engine, **values)
