"""One scenario through the graph with the diagnosers under test (``python -m k11_runner``).

Each diagnoser is ``(PKG, EXE)`` or one command line (a stranger's node runs
unchanged); the oracle is ``--oracle-diagnosis DELAY_S``. All of them run side by
side in one run (the n-th as process k11_dx_<n>), and the run folder's
``diagnoses.jsonl`` is read back. A run that fails is a result with its exit code
and the tail of its output, never an exception. With ``no_sync`` the diagnosers under
test are not waited for at the sync point (``--no-sync dx``: nodes that do not speak
SyncAck); the run then starts once each has joined, is paced (``pace``; default the
runner's, 10x real time) and is not bit-reproducible.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Union

from . import records as rec

Diagnoser = Union[Sequence[str], str]  # (PKG, EXE) or a command line
EXIT_USAGE = 2


def dx_args(diagnoser: Diagnoser) -> List[str]:
    """The runner's --dx arguments for one diagnoser."""
    if isinstance(diagnoser, str):
        return ['--dx', diagnoser]
    parts = list(diagnoser)
    if len(parts) == 1:
        return ['--dx', parts[0]]
    if len(parts) == 2 and not any(' ' in p for p in parts):
        return ['--dx', *parts]
    return ['--dx', ' '.join(parts)]


def process_labels(diagnosers: Sequence[Diagnoser], oracle: bool) -> List[str]:
    """The run's process labels of the diagnosers, in order (k11_runner's naming)."""
    labels = ['k11_dx' if n == 1 else f'k11_dx_{n}' for n in range(1, len(diagnosers) + 1)]
    return labels + (['k11_dx_oracle'] if oracle else [])


@dataclass
class RunResult:
    scenario: str
    out: str
    exit_code: int
    records: List[rec.DiagnosisRecord] = field(default_factory=list)
    problems: List[str] = field(default_factory=list)
    info: Dict[str, Any] = field(default_factory=dict)
    output_tail: str = ''
    wall_s: float = 0.0

    @property
    def sim_time_s(self) -> Optional[float]:
        value = self.info.get('sim_time_s')
        return float(value) if isinstance(value, (int, float)) else None


def build_command(scenario_file: str, out: str, diagnosers: Sequence[Diagnoser],
                  oracle_delay_s: Optional[float], domain_id: int,
                  max_sim_time_s: Optional[float] = None, wall_timeout_s: float = 1800.0,
                  extra: Sequence[str] = (), no_sync: bool = False,
                  pace: Optional[float] = None, lc_diagnosers: str = 'none',
                  engine: str = 'graph') -> List[str]:
    # --no-loop: the diagnosers under test only (no prognoser or decision maker re-planning
    # the drive), the runner's fixed tour at the scenario's speed, as the paper scores DX.
    # The runner is the installed k11_runner package, run as a module. The controller acts
    # on lc_diagnosers only (default none): a diagnoser's inputs must not depend on which
    # other diagnosers are in the graph (the controller would follow their diagnoses).
    cmd = [sys.executable, '-m', 'k11_runner', '--no-loop', '--scenario', scenario_file,
           '--out', out, '--force', '--quiet', '--domain-id', str(domain_id),
           '--wall-timeout', repr(float(wall_timeout_s)), '--lc-diagnosers', lc_diagnosers]
    if max_sim_time_s is not None:
        cmd += ['--max-sim-time', repr(float(max_sim_time_s))]
    for d in diagnosers:
        cmd += dx_args(d)
    if oracle_delay_s is not None:
        cmd += ['--oracle-diagnosis', repr(float(oracle_delay_s))]
    if no_sync and diagnosers:
        cmd += ['--no-sync', 'dx']
    if pace is not None:
        cmd += ['--pace', repr(float(pace))]
    if engine != 'graph':
        cmd += ['--engine', engine]
    return cmd + list(extra)


OUR_DIAGNOSERS = (('k11_dx', 'qed_node'), ('k11_dx', 'mmae_node'))


def engine_for(diagnosers: Sequence[Diagnoser], no_sync: bool = False,
               pace: Optional[float] = None) -> str:
    """'inprocess' when every diagnoser is ours (QED, MMAE; the oracle always is) and the
    runs need nothing of the graph (no_sync, a pace), else 'graph' (k11_inprocess: the same
    records either way)."""
    ours = all(not isinstance(d, str) and tuple(d) in OUR_DIAGNOSERS for d in diagnosers)
    return 'inprocess' if ours and not no_sync and pace is None else 'graph'


def run_scenario(name: str, scenario_file: str, out: str, diagnosers: Sequence[Diagnoser],
                 oracle_delay_s: Optional[float], domain_id: int,
                 max_sim_time_s: Optional[float] = None, wall_timeout_s: float = 1800.0,
                 extra: Sequence[str] = (), domain_retries: int = 3, no_sync: bool = False,
                 pace: Optional[float] = None, lc_diagnosers: str = 'none',
                 engine: str = 'graph') -> RunResult:
    """Run one scenario; a ROS domain found busy is retried on the next ids."""
    import time
    start = time.monotonic()
    for attempt in range(domain_retries + 1):
        domain = domain_id + attempt
        cmd = build_command(scenario_file, out, diagnosers, oracle_delay_s, domain,
                            max_sim_time_s, wall_timeout_s, extra, no_sync, pace,
                            lc_diagnosers, engine)
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True,
                                  timeout=wall_timeout_s + 120.0)
            code, text = proc.returncode, proc.stdout + proc.stderr
        except subprocess.TimeoutExpired as exc:
            code = -1
            text = f'{exc}'
        # the runner's one line for a busy domain (older runners: 'already carries')
        busy = 'ROS domain' in text and ('is in use' in text or 'already carries' in text)
        if not (code == EXIT_USAGE and busy):
            break
    result = RunResult(name, out, code, output_tail='\n'.join(text.splitlines()[-8:]),
                       wall_s=time.monotonic() - start)
    info_path = os.path.join(out, 'run_info.json')
    try:
        with open(info_path, encoding='utf-8') as handle:
            result.info = json.load(handle)
    except (OSError, ValueError) as exc:
        result.problems.append(f'{name}: no run_info.json ({exc})')
    if code != 0:
        result.problems.append(f'{name}: the run exited with code {code}: '
                               + (result.output_tail.splitlines() or ['(no output)'])[-1])
    path = os.path.join(out, rec.FILE_NAME)
    if os.path.exists(path) or code == 0:
        result.records, problems = rec.load(path)
        result.problems += problems
    return result
