"""What a run is: a frozen, validated :class:`RunSpec` (ROS-free).

A spec is made in Python (``RunSpec(scenario='nominal', max_sim_time_s=120)``), from
the command line (``k11_runner.cli``, the options of ``./k11 mission``) or from a YAML
file of the same field names (:meth:`RunSpec.from_yaml`). Its values are checked when
it is made (:class:`SpecError`, one line naming the field); the files it names
(scenario, mission) are read by :meth:`RunSpec.resolve`, which gives the
:class:`ResolvedRun` that ``run()`` starts: the scenario's own settings applied where the
spec leaves them open.

The scenario file's ``duration_s``, ``cruise_speed_m_s``, ``locomotion`` and ``stop_on``
apply when the file sets them: ``duration_s`` is the max simulated time unless
``max_sim_time_s`` is given, ``cruise_speed_m_s`` the speed unless ``speed_m_s``,
``locomotion`` the control law unless ``controller`` (``proportional`` -> proportional,
``friction_robust`` -> auto: the robust law engages once a friction fault is
identified), ``stop_on`` the EOL events that end the run. The decision maker is told
the scenario's ``duration_s`` (else the max simulated time) as the mission's time
limit: a shorter ``max_sim_time_s`` only cuts the run short and leaves the decisions as
in the full run.
"""
from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field, fields, replace
from typing import TYPE_CHECKING, Any, Dict, Mapping, Optional, Tuple, Union

if TYPE_CHECKING:
    from k11_core.mission import Mission
    from k11_core.rover import Scenario

NodeChoice = Union[Tuple[str, str], str]   # (PKG, EXE) or one command line
ROLES = ('dx', 'px', 'dm')
CONTROLLERS = ('auto', 'proportional', 'friction_robust')
STORAGES = ('mcap', 'sqlite3')
LOOP_SCENARIO = 'parasitic_load'   # the loop's default: shows it at work (paper 8.2)
NO_LOOP_SCENARIO = 'nominal'
LOOP_GRAPH = 'loop'                # k11_bringup's launch/loop.launch.yaml
NO_LOOP_GRAPH = 'bare'             # k11_bringup's launch/bare.launch.yaml
MAX_SPEED_M_S = 1.6   # the rover's wheel speed limit (8 rad/s) times the wheel radius (0.2 m)
DEFAULT_MAX_SIM_TIME_S = 30000.0
MAX_SIM_TIME_S = 1.0e7   # the simulator's duration_s limit (k11_core.faults.MAX_TIME_S)
CONTROLLER_OF_LOCOMOTION = {'proportional': 'proportional', 'friction_robust': 'auto'}
NO_SYNC_PACE = 10.0   # max real-time factor of a run with a role outside the sync point


class SpecError(ValueError):
    """A bad run option or file: one line, nothing started (the command's exit code 2)."""

    def __str__(self) -> str:
        # Parser messages (YAML) span lines: the error is one line.
        return ' '.join(super().__str__().split())


def valid_domain_id(domain_id: int) -> bool:
    """ROS 2 on Linux: 0-101 and 215-232."""
    return 0 <= domain_id <= 101 or 215 <= domain_id <= 232


def _node_choice(value: Any, what: str) -> NodeChoice:
    """('PKG', 'EXE') from a pair of words, a command line from one string (or words with
    spaces), as --dx takes them."""
    if isinstance(value, str):
        words = [value]
    elif isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
        words = list(value)
    else:
        raise SpecError(f'{what}: expected [PKG, EXE] or a command line, got {value!r}')
    if not words or not all(w.strip() for w in words):
        raise SpecError(f'{what}: empty node choice')
    if len(words) == 2 and not any(' ' in w for w in words):
        return (words[0], words[1])
    return ' '.join(words)


ENGINES = ('graph', 'inprocess')


@dataclass(frozen=True)
class RunSpec:
    """One run of the graph. Times in s, speeds in m/s; ``None`` = the default named."""

    scenario: Optional[str] = None
    """Scenario name (in k11_core's scenarios) or YAML path; default parasitic_load with the
    loop, nominal without."""
    loop: bool = True
    """The whole PDM loop (graph 'loop': QED, the prognoser, the decision maker). False: the
    graph 'bare' (simulator + controller) plus the roles given; without a decision maker
    the runner plans the exact shortest open tour at the cruise speed."""
    mission: Optional[str] = None
    """Mission YAML path (default: the reference mission)."""
    speed_m_s: Optional[float] = None
    """Cruise speed in (0, 1.6] (default: the scenario's cruise_speed_m_s, else the
    mission's)."""
    controller: Optional[str] = None
    """Locomotion law: auto | proportional | friction_robust (default: from the scenario's
    locomotion, else auto)."""
    lc_diagnosers: str = 'all'
    """The diagnosers the locomotion controller acts on (its ``diagnosers`` parameter):
    'all', 'none' (the plant then depends on no diagnoser: dx-score's default), or
    comma-separated names as the Diagnosis messages carry them (qed, mmae, oracle)."""
    max_sim_time_s: Optional[float] = None
    """Stop at this simulated time (default: the scenario's duration_s, else 30000)."""
    out: Optional[str] = None
    """The run folder (default runs_dir/<time>_<scenario>, made unique)."""
    force: bool = False
    """Replace an existing ``out``."""
    runs_dir: str = 'runs'
    """Where default run folders go (relative: to the working directory)."""
    domain_id: Optional[int] = None
    """ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else one derived from the process id)."""
    wall_timeout_s: float = 3600.0
    hang_timeout_s: float = 60.0
    """Stop a run whose simulated time does not advance for this long (wall s)."""
    startup_timeout_s: float = 300.0
    """The same limit before simulated time first advances (wall s): the start-up imports,
    compiles kernels on a cold cache, calibrates the decision maker's model and solves
    the first plan, which can take minutes on a loaded machine."""
    oracle_delay_s: Optional[float] = None
    """Also run the oracle diagnoser (k11_dx oracle_node) with this delay after each onset."""
    graph: Optional[str] = None
    """Graph file path or name in k11_bringup's launch/ (default 'loop', or 'bare')."""
    dx: Tuple[NodeChoice, ...] = ()
    """Diagnosers as process k11_dx, k11_dx_2, ... (in place of the graph's or added)."""
    px: Optional[NodeChoice] = None
    dm: Optional[NodeChoice] = None
    no_sync: Tuple[str, ...] = ()
    """Roles not waited for at the sync point (the run is then not reproducible). Simulated
    time still starts only once a node of each such process has joined (k11_runner.join)."""
    max_real_time_factor: Optional[float] = None
    """The pace: simulated time runs at most this many times faster than wall time (the
    recorder holds its SyncAck of block k until wall start + t_k / X), so a node outside
    the sync point keeps up; > 0, ``inf`` = unlimited. None: unlimited when every role
    speaks the sync point, NO_SYNC_PACE (10x) with ``no_sync`` (k11_dx/README.md)."""
    record: Optional[str] = None
    """Record a rosbag2 bag into this folder ('' = <run folder>/bag; None = no bag)."""
    record_topics: Tuple[str, ...] = ()
    record_storage: str = 'mcap'
    quiet: bool = False
    """No progress lines (the header and the summary are still printed)."""
    attach: bool = False
    """Start no process: join a graph already running on the domain (e.g. started by
    ``ros2 launch k11_bringup loop.launch.yaml``) as its recorder, and end it as a run
    does. The spec must say what that graph is (loop or not, scenario, mission)."""
    engine: str = 'graph'
    """How the run is stepped: 'graph' (every role a process of its own, through the
    middleware and the sync point) or 'inprocess' (the cores of the project's own nodes
    stepped in this process with the graph's block semantics, ``k11_inprocess.engine``:
    the same records, bit for bit, faster; refused with a third party's node, a bag
    record, attach or no_sync, which need the graph)."""
    gs: bool = False
    """Also start the ground station (k11_gs gs_node: a web page of the run on 127.0.0.1,
    its URL with the session token printed and in ``<run folder>/gs_url.txt``). Not a sync
    participant: it changes nothing in the run unless its controls are used."""
    gs_port: int = 8011
    """The ground station's TCP port (0: any free one)."""
    command: Tuple[str, ...] = field(default=(), compare=False)
    """The command line that made the spec (run_info.json); () = from Python."""

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        def number(name: str, value: Any) -> Optional[float]:
            if value is None:
                return None
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise SpecError(f'{name} must be a number, got {value!r}')
            return float(value)

        for name in ('speed_m_s', 'max_sim_time_s', 'wall_timeout_s', 'hang_timeout_s',
                     'startup_timeout_s', 'oracle_delay_s', 'max_real_time_factor'):
            put(name, number(name, getattr(self, name)))
        pace = self.max_real_time_factor
        if pace is not None and not (pace > 0.0):   # inf: unlimited; NaN refused too
            raise SpecError(f'max_real_time_factor must be > 0 (inf: unlimited), got {pace:g}')
        hang = self.hang_timeout_s
        if pace is not None and hang is not None and pace * hang <= 1.0:
            raise SpecError(f'max_real_time_factor {pace:g} holds each 1 s sync block '
                            f'{1.0 / pace:g} s, not less than hang_timeout_s ({hang:g} s): '
                            'the run would be stopped as hung')
        for name in ('max_sim_time_s', 'wall_timeout_s', 'hang_timeout_s', 'startup_timeout_s'):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0.0):
                raise SpecError(f'{name} must be a positive number of seconds, got {value:g}')
        if self.max_sim_time_s is not None and self.max_sim_time_s > MAX_SIM_TIME_S:
            raise SpecError(f'max_sim_time_s must be at most {MAX_SIM_TIME_S:g} s, got '
                            f'{self.max_sim_time_s:g}')
        if self.speed_m_s is not None and not (math.isfinite(self.speed_m_s)
                                               and 0.0 < self.speed_m_s <= MAX_SPEED_M_S):
            raise SpecError(f'speed_m_s must be in (0, {MAX_SPEED_M_S}] m/s, got '
                            f'{self.speed_m_s:g}')
        if self.oracle_delay_s is not None and not (math.isfinite(self.oracle_delay_s)
                                                    and self.oracle_delay_s >= 0.0):
            raise SpecError(f'oracle_delay_s must be >= 0 s, got {self.oracle_delay_s:g}')
        if self.controller is not None and self.controller not in CONTROLLERS:
            raise SpecError(f'controller must be one of {", ".join(CONTROLLERS)}, got '
                            f'{self.controller!r}')
        from k11_core.diagnosis import parse_diagnosers
        try:
            names = parse_diagnosers(self.lc_diagnosers)
        except ValueError as exc:
            raise SpecError(f'lc_diagnosers: {exc}') from None
        if not all(n.replace('_', '').isalnum() and n.isascii() for n in names):
            raise SpecError(f'lc_diagnosers: names are letters, digits and _ (comma-'
                            f'separated), or all, or none; got {self.lc_diagnosers!r}')
        if self.record_storage not in STORAGES:
            raise SpecError(f'record_storage must be one of {", ".join(STORAGES)}, got '
                            f'{self.record_storage!r}')
        if self.domain_id is not None:
            if isinstance(self.domain_id, bool) or not isinstance(self.domain_id, int):
                raise SpecError(f'domain_id must be an integer, got {self.domain_id!r}')
            if not valid_domain_id(self.domain_id):
                raise SpecError('domain_id must be in 0-101 or 215-232 (ROS 2 on Linux), got '
                                f'{self.domain_id}')
        if isinstance(self.gs_port, bool) or not isinstance(self.gs_port, int) \
                or not 0 <= self.gs_port <= 65535:
            raise SpecError(f'gs_port must be a TCP port 0-65535, got {self.gs_port!r}')
        for name in ('scenario', 'mission', 'out', 'graph', 'record'):
            value = getattr(self, name)
            if value is not None and not isinstance(value, (str, os.PathLike)):
                raise SpecError(f'{name} must be a string or path, got {value!r}')
            if value is not None:
                put(name, os.fspath(value))
        if not isinstance(self.runs_dir, (str, os.PathLike)):
            raise SpecError(f'runs_dir must be a string or path, got {self.runs_dir!r}')
        put('runs_dir', os.fspath(self.runs_dir))
        dx = self.dx
        if isinstance(dx, str) or (isinstance(dx, (list, tuple)) and len(dx) == 2
                                   and all(isinstance(d, str) for d in dx)
                                   and not any(' ' in d for d in dx)):
            dx = (dx,)   # one diagnoser given alone
        put('dx', tuple(_node_choice(d, f'dx[{n}]') for n, d in enumerate(dx or ())))
        for role in ('px', 'dm'):
            value = getattr(self, role)
            if value is not None:
                put(role, _node_choice(value, role))
        no_sync = tuple(self.no_sync or ())
        for role in no_sync:
            if role not in ROLES:
                raise SpecError(f'no_sync: unknown role {role!r} (roles: {", ".join(ROLES)})')
            if not self.has_role(role):
                raise SpecError(f'no_sync {role} without a {role} node (--{role}, or the loop)')
        put('no_sync', no_sync)
        if self.engine not in ENGINES:
            raise SpecError(f'engine must be one of {", ".join(ENGINES)}, got {self.engine!r}')
        if self.engine == 'inprocess':
            needs = [what for what, given in (('attach', self.attach),
                                              ('record (a bag)', self.record is not None),
                                              ('no_sync', bool(no_sync)),
                                              ('gs (the ground station)', self.gs)) if given]
            if needs:
                raise SpecError(f"engine 'inprocess' steps the project's own cores in one "
                                f"process: {', '.join(needs)} needs the graph (engine 'graph')")
        put('record_topics', tuple(t.strip() for t in self.record_topics if t.strip()))
        put('command', tuple(self.command))

    # -- derived ------------------------------------------------------------------
    def has_role(self, role: str) -> bool:
        """Whether the run has a node of ``role``: the loop has all three."""
        return self.loop or bool(self.dx if role == 'dx' else getattr(self, role))

    @property
    def real_time_factor(self) -> float:
        """The run's pace (``max_real_time_factor`` or its default; inf = unlimited)."""
        if self.max_real_time_factor is not None:
            return self.max_real_time_factor
        return NO_SYNC_PACE if self.no_sync else math.inf

    @property
    def scenario_name(self) -> str:
        return self.scenario or (LOOP_SCENARIO if self.loop else NO_LOOP_SCENARIO)

    @property
    def graph_name(self) -> str:
        return self.graph or (LOOP_GRAPH if self.loop else NO_LOOP_GRAPH)

    def replace(self, **changes: Any) -> 'RunSpec':
        """A copy with ``changes`` (validated again)."""
        return replace(self, **changes)

    def to_dict(self) -> Dict[str, Any]:
        """The spec as plain data (YAML-ready; from_dict reads it back)."""
        data = asdict(self)
        data['dx'] = [list(d) if isinstance(d, tuple) else d for d in self.dx]
        for role in ('px', 'dm'):
            if isinstance(data[role], tuple):
                data[role] = list(data[role])
        for name in ('no_sync', 'record_topics', 'command'):
            data[name] = list(data[name])
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], where: str = 'run spec') -> 'RunSpec':
        if not isinstance(data, Mapping):
            raise SpecError(f'{where}: expected a mapping of run options, got '
                            f'{type(data).__name__}')
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise SpecError(f"{where}: unknown key '{unknown[0]}' (keys: "
                            f"{', '.join(sorted(known))})")
        values = dict(data)
        for name in ('no_sync', 'record_topics', 'command'):
            if name in values and values[name] is not None:
                if not isinstance(values[name], (list, tuple)):
                    raise SpecError(f"{where}: key '{name}': expected a list")
                values[name] = tuple(values[name])
        if values.get('dx') is not None and isinstance(values['dx'], list):
            values['dx'] = tuple(tuple(d) if isinstance(d, list) else d for d in values['dx'])
        try:
            return cls(**values)
        except SpecError as exc:
            raise SpecError(f'{where}: {exc}') from None

    @classmethod
    def from_yaml(cls, path: str) -> 'RunSpec':
        """A spec from a YAML file of RunSpec's field names; one-line SpecError naming the
        file and the key."""
        from k11_core.yamlfile import YamlFileError, load_mapping
        try:
            data = load_mapping(path, 'run spec')
        except YamlFileError as exc:
            raise SpecError(str(exc)) from None
        return cls.from_dict(data, f"run spec '{path}'")

    def resolve(self) -> 'ResolvedRun':
        """Read the scenario and mission files; the run's settings (SpecError on a bad file)."""
        return resolve(self)


@dataclass(frozen=True)
class ResolvedRun:
    """A spec with its files read and the scenario's settings applied."""
    spec: RunSpec
    scenario_file: str
    scenario: 'Scenario'
    mission_file: str
    mission: 'Mission'
    speed_m_s: float
    controller: str
    max_sim_time_s: float
    mission_time_limit_s: float
    """The decision maker's limit: the scenario's duration_s, else max_sim_time_s."""
    stop_on: Optional[Tuple[str, ...]]
    """EOL events that end the run (None: any)."""
    domain_id: int


def scenario_path(name_or_path: str) -> str:
    """A scenario file: an existing path, else a name in k11_core's scenarios."""
    from k11_core.rover.scenario import scenario_dir
    if os.path.isfile(name_or_path):
        return os.path.abspath(name_or_path)
    candidate = os.path.join(scenario_dir(), f'{name_or_path}.yaml')
    if os.path.isfile(candidate):
        return candidate
    known = sorted(f[:-5] for f in os.listdir(scenario_dir()) if f.endswith('.yaml'))
    raise SpecError(f"unknown scenario '{name_or_path}': not a file, and not one of {known}")


def _file_error(what: str, path: str, exc: Exception) -> SpecError:
    text = str(exc)
    return SpecError(text if path in text else f'{what} {path}: {text}')


def default_domain_id() -> int:
    """$ROS_DOMAIN_ID, else one derived from the process id (concurrent runs do not meet)."""
    text = os.environ.get('ROS_DOMAIN_ID', '')
    try:
        return int(text) if text.strip() else 1 + os.getpid() % 100
    except ValueError:
        raise SpecError(f'ROS_DOMAIN_ID={text!r} is not an integer') from None


def resolve(spec: RunSpec) -> ResolvedRun:
    from k11_core.mission import MAX_EXACT_TOUR_WAYPOINTS, REFERENCE_MISSION_PATH, load_mission
    from k11_core.rover import load_scenario
    scenario_file = scenario_path(spec.scenario_name)
    try:
        scenario = load_scenario(scenario_file)
    except (OSError, ValueError) as exc:
        raise _file_error('scenario', scenario_file, exc) from None
    mission_file = os.path.abspath(spec.mission or REFERENCE_MISSION_PATH)
    try:
        mission = load_mission(mission_file)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise _file_error('mission', mission_file, exc) from None
    if len(mission.waypoints) > MAX_EXACT_TOUR_WAYPOINTS:
        raise SpecError(f"mission '{mission_file}': key 'waypoints': {len(mission.waypoints)} "
                        f"waypoints; the runner's plan (the exact shortest tour) takes at most "
                        f'{MAX_EXACT_TOUR_WAYPOINTS}')
    given = set(scenario.keys_given)
    where = f"scenario '{scenario_file}'"
    max_sim = spec.max_sim_time_s
    if max_sim is None:
        max_sim = scenario.duration_s if 'duration_s' in given else DEFAULT_MAX_SIM_TIME_S
    time_limit = scenario.duration_s if 'duration_s' in given else max_sim
    speed = spec.speed_m_s
    if speed is None and 'cruise_speed_m_s' in given:
        if not 0.0 < scenario.cruise_speed_m_s <= MAX_SPEED_M_S:
            raise SpecError(f"{where}: key 'cruise_speed_m_s': {scenario.cruise_speed_m_s:g} "
                            f"m/s cannot be a mission's cruise speed: expected (0, "
                            f'{MAX_SPEED_M_S}] m/s (or give --speed)')
        speed = scenario.cruise_speed_m_s
    if speed is None:
        speed = mission.cruise_speed_m_s
    controller = spec.controller
    if controller is None:
        controller = (CONTROLLER_OF_LOCOMOTION[scenario.locomotion]
                      if 'locomotion' in given else 'auto')
    stop_on = tuple(scenario.stop_on) if 'stop_on' in given else None
    if spec.record and os.path.exists(spec.record):
        raise SpecError(f'record (--record) {os.path.abspath(spec.record)} exists: a bag '
                        'folder must be new')
    if spec.out and os.path.exists(spec.out) and not spec.force:
        raise SpecError(f'run folder {spec.out} exists: choose another --out, or --force to '
                        'replace it')
    domain = spec.domain_id if spec.domain_id is not None else default_domain_id()
    if not valid_domain_id(domain):
        raise SpecError(f'domain_id must be in 0-101 or 215-232 (ROS 2 on Linux), got {domain}')
    return ResolvedRun(spec, scenario_file, scenario, mission_file, mission, float(speed),
                       controller, float(max_sim), float(time_limit), stop_on, domain)
