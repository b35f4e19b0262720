"""The campaign's scorecard as markdown with its pictures (``figures``), from the store.

Per configuration, each figure with its 95 % interval (``stats``): DX on the fault runs
(detection rate, correct-unique isolation rate, detection and isolation delays) and false
alarms per hour over the nominal hours of every run; PX on the runs whose event happened
(alpha-lambda met, coverage of p5-p95, relative RUL error by lambda band); DM (reward
kept of the first plan's promise, waypoints lost); the loop (mission success, runs ending
in an EOL event). DX rates also per fault family and magnitude band. Then, for each pair
of configurations, the paired comparison of the headline figures on the scenarios both
ran. Only runs with status ok are scored; the failed ones are counted.
"""
from __future__ import annotations

import itertools
import os
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Mapping, Sequence, Tuple

from . import stats
from .scores import BAND_COLUMNS, expected_diagnosers
from .store import STATUS_OK, ResultStore

Row = Mapping[str, Any]


def _flag(column: str) -> Callable[[Row], Any]:
    return lambda r: None if r[column] is None else float(bool(r[column]))


def _num(column: str) -> Callable[[Row], Any]:
    return lambda r: r[column]


def _est(rows: Sequence[Row], value: Callable[[Row], Any], seed: int) -> str:
    return stats.bootstrap_mean([value(r) for r in rows], seed).text()


def _ended_by_eol(row: Row) -> Any:
    return None if row['eol_events'] is None else float(row['eol_events'] > 0)


COMPARED: Tuple[Tuple[str, str, str, bool, bool], ...] = (
    # (table, column, label, higher is better, binary)
    ('dx', 'detected', 'detection (fault runs)', True, True),
    ('dx', 'correct_unique', 'correct-unique isolation', True, True),
    ('dx', 'detection_delay_s', 'detection delay, s', False, False),
    ('dm', 'reward_kept', 'reward kept of the promise', True, False),
    ('run', 'mission_success', 'mission success', True, True),
)


@dataclass
class Tables:
    """The rows the scorecard reads: every run, the ok ones, and their box rows (dx: the
    judged diagnoser's only)."""

    runs: List[Dict[str, Any]]
    runs_ok: List[Dict[str, Any]]
    dx: List[Dict[str, Any]]
    px: List[Dict[str, Any]]
    dm: List[Dict[str, Any]]
    judged: Dict[str, str]
    """Configuration -> the diagnoser it is judged by: its first of ours (qed, mmae), else
    the first that published (by name)."""


def collect(store: ResultStore) -> Tables:
    """The scorecard's rows from the store (module doc)."""
    runs = list(store.rows('run'))
    ok = {(r['scenario_index'], r['configuration']) for r in runs if r['status'] == STATUS_OK}

    def of_ok(table: str) -> List[Dict[str, Any]]:
        return [r for r in store.rows(table) if (r['scenario_index'], r['configuration']) in ok]
    dx_all = of_ok('dx')
    judged: Dict[str, str] = {}
    for c in store.campaign.configurations:
        ours = expected_diagnosers(c.dx, False, c.loop)
        if ours:
            judged[c.name] = ours[0]
    for r in dx_all:
        judged.setdefault(r['configuration'], r['diagnoser'])
    return Tables(runs, [r for r in runs if r['status'] == STATUS_OK],
                  [r for r in dx_all if judged.get(r['configuration']) == r['diagnoser']],
                  of_ok('px'), of_ok('dm'), judged)


def markdown(store: ResultStore, seed: int = 1, figures: Sequence[str] = ()) -> str:
    """The scorecard (module doc); ``figures``: picture files to show (relative paths)."""
    campaign = store.campaign
    names = campaign.configuration_names
    t = collect(store)
    runs, runs_ok, dx, px, dm, first_dx = t.runs, t.runs_ok, t.dx, t.px, t.dm, t.judged
    out = [f'# Campaign {campaign.name} ({store.campaign_id})', '',
           f'{campaign.scenarios} scenarios x {len(names)} configurations: '
           f'{len(runs)} runs in the store, {len(runs) - len(runs_ok)} failed.', '',
           'Figures: value [95 % interval] (n).', '']
    out += [f'![{os.path.splitext(os.path.basename(f))[0]}]({f})' for f in figures]
    if figures:
        out.append('')
    for name in names:
        fx = [r for r in dx if r['configuration'] == name and not r['nominal']]
        dx_c = [r for r in dx if r['configuration'] == name]
        fa = stats.false_alarms_per_hour([r['false_positives'] for r in dx_c],
                                         [r['exposure_s'] for r in dx_c])
        pc = [r for r in px if r['configuration'] == name and r['scored_predictions']]
        mc = [r for r in dm if r['configuration'] == name]
        lc = [r for r in runs_ok if r['configuration'] == name]
        engines = sorted({str(r.get('engine')) for r in runs if r['configuration'] == name})
        out += [f'## {name}', '',
                f'* ran through: {", ".join(engines) or "nothing yet"} (the engine of each '
                "run is its store row's `engine`; both give the same records)",
                f'* diagnoser judged: {first_dx.get(name, "none")}',
                f'* detection rate: {_est(fx, _flag("detected"), seed)}',
                f'* correct-unique isolation: {_est(fx, _flag("correct_unique"), seed)}',
                f'* detection delay, s: {_est(fx, _num("detection_delay_s"), seed)}',
                f'* isolation delay, s: {_est(fx, _num("isolation_delay_s"), seed)}',
                f'* false alarms per hour: {fa.text()} false alarms over '
                f'{sum(r["exposure_s"] or 0.0 for r in dx_c) / 3600.0:.3g} nominal hours',
                f'* alpha-lambda (0.05) met: {_est(pc, _flag("alpha_lambda_met"), seed)}',
                f'* relative accuracy at lambda 0.1: {_est(pc, _num("ra_at_lambda"), seed)}',
                f'* prognostic horizon (alpha 0.05), s: {_est(pc, _num("ph_s"), seed)}',
                f'* p5-p95 coverage: {_est(pc, _num("coverage_p5_p95"), seed)}']
        for column in BAND_COLUMNS:
            out.append(f'* {column}: {_est(pc, _num(column), seed)}')
        out += [f'* reward kept of the promise: {_est(mc, _num("reward_kept"), seed)}',
                f'* waypoints lost: {_est(mc, _num("waypoints_lost"), seed)}',
                f'* mission success: {_est(lc, _flag("mission_success"), seed)}',
                f'* runs ending in an EOL event: {_est(lc, _ended_by_eol, seed)}',
                '']
        for label, key in (('fault family', 'scenario_family'), ('magnitude band',
                                                                 'scenario_band')):
            groups = stats.grouped(fx, lambda r, key=key: r[key], _flag('detected'), seed)
            iso = stats.grouped(fx, lambda r, key=key: r[key], _flag('correct_unique'), seed)
            out += [f'| {label} | detection | correct-unique |', '|---|---|---|']
            out += [f'| {g} | {groups[g].text()} | {iso[g].text()} |' for g in groups]
            out.append('')
    tables = {'dx': [r for r in dx if not r['nominal']], 'dm': dm, 'run': runs_ok}
    for a, b in itertools.combinations(names, 2):
        out += [f'## {a} against {b} (paired, same scenarios)', '']
        for table, column, label, higher, binary in COMPARED:
            rows = tables[table]
            xa, xb = stats.paired_columns(rows, a, b, column)
            if binary:
                xa = [None if v is None else float(bool(v)) for v in xa]
                xb = [None if v is None else float(bool(v)) for v in xb]
            if not xa:
                out.append(f'* {label}: no scenario both ran')
                continue
            c = stats.paired(xa, xb, seed, a, b, higher_is_better=higher, binary=binary)
            out.append(f'* {label}: {c.text()}')
        out.append('')
    return '\n'.join(out).rstrip() + '\n'


def write(store: ResultStore, path: str, seed: int = 1) -> List[str]:
    """Write the scorecard to ``path`` (markdown) and its pictures beside it
    (``<name>_<figure>.png``, ``figures.write_all``); returns the files written."""
    from k11_runner.folder import atomic_write

    from .figures import write_all
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    stem = os.path.splitext(os.path.basename(path))[0]
    pictures = write_all(collect(store), store.campaign.configuration_names, folder, stem,
                         seed)
    atomic_write(path, markdown(store, seed, [os.path.basename(p) for p in pictures]))
    return [path, *pictures]
