"""The scorecard's outputs: a markdown report, a CSV of every metric, one timing
diagram per scenario (as the paper's Figs. 10, 12, 13: per diagnoser, bars while it
is DETECTED / ISOLATED / IDENTIFIED, the injection marked)."""
from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence

from k11_core.diagnosis import DiagnosisStatus, status_name
from k11_core.faults import FaultInjection, Progression

from .floor import CusumFloor, floor_absence
from .metrics import Isolation, Metrics
from .records import DiagnosisRecord


@dataclass
class ScenarioScore:
    scenario: str
    truth: Sequence[FaultInjection]
    metrics: List[Metrics]
    contract: Dict[str, List[str]] = field(default_factory=dict)
    """Validator lines per diagnoser."""
    run_problems: List[str] = field(default_factory=list)
    end_s: float = math.nan
    floor: Optional[CusumFloor] = None
    """The CUSUM detection-delay floor of the scenario's fault (``floor.cusum_floor``)."""

    @property
    def floor_absence(self) -> str:
        """'' when the floor exists for this run; else why not (``floor.floor_absence``:
        not computed, not applicable, not finite, or beyond the end of the run)."""
        onset = min((f.onset_time_s for f in self.truth), default=math.nan)
        return floor_absence(self.floor, onset, self.end_s)

    @property
    def floor_s(self) -> float:
        """The floor, s; NaN when it does not exist (``floor_absence``)."""
        return self.floor.floor_s if self.floor is not None and not self.floor_absence \
            else math.nan

    def over_floor(self, m: Metrics) -> float:
        """Detection delay / floor (NaN when either does not exist)."""
        f = self.floor_s
        return m.detection_time_s / f if m.detected and f > 0 else math.nan


@dataclass
class ProcessCost:
    label: str
    command: str
    runs: int = 0
    cpu_s: List[float] = field(default_factory=list)
    sim_s: List[float] = field(default_factory=list)
    peak_mb: List[float] = field(default_factory=list)

    @property
    def mean_cpu_s(self) -> float:
        return sum(self.cpu_s) / len(self.cpu_s) if self.cpu_s else math.nan

    @property
    def cpu_per_sim_hour_s(self) -> float:
        sim = sum(self.sim_s)
        return 3600.0 * sum(self.cpu_s) / sim if self.cpu_s and sim > 0 else math.nan

    @property
    def max_peak_mb(self) -> float:
        return max(self.peak_mb) if self.peak_mb else math.nan


def truth_text(truth: Sequence[FaultInjection]) -> str:
    if not truth:
        return 'nominal'
    parts = []
    for f in truth:
        size = f' {f.magnitude:g}' if f.parsed.mode.has_magnitude else ''
        grow = (f' (progressive {f.growth_rate_per_s:g}/s)'
                if f.progression is Progression.PROGRESSIVE else '')
        parts.append(f'{f.fault_id}{size} at {f.onset_time_s:g} s{grow}')
    return '; '.join(parts)


def _t(x: float) -> str:
    return '—' if not math.isfinite(x) else f'{x:.2f}'


def _pct(x: float) -> str:
    if math.isnan(x):
        return '—'
    return 'none' if math.isinf(x) else f'{100 * x:.1f} %'


CSV_COLUMNS = ('scenario', 'truth', 'diagnoser', 'messages', 'onset_s', 'end_s',
               'detection_time_s', 'false_positives', 'false_negative', 'isolation',
               'group_size', 'isolation_time_s', 'settling_time_s', 'identification_time_s',
               'classification_error', 'identification_error_mean',
               'identification_error_final', 'identification_error_50s', 'final_status',
               'final_candidates', 'contract_problems', 'cusum_floor_s', 'cusum_floor_channel',
               'cusum_floor_note', 'detection_over_floor', 'notes')


def _status_text(status: int) -> str:
    return status_name(status) if 0 <= status < len(DiagnosisStatus) else str(status)


def csv_text(scores: Sequence[ScenarioScore]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator='\n')
    w.writerow(CSV_COLUMNS)
    for s in scores:
        for m in s.metrics:
            w.writerow([s.scenario, truth_text(s.truth), m.diagnoser, m.messages,
                        _num(m.onset_s), _num(m.end_s), _num(m.detection_time_s),
                        m.false_positives, int(m.false_negative),
                        m.isolation.value if m.isolation is not None else '', m.group_size,
                        _num(m.isolation_time_s), _num(m.settling_time_s),
                        _num(m.identification_time_s), _num(m.classification_error),
                        _num(m.identification_error_mean), _num(m.identification_error_final),
                        _num(m.identification_error_50s), _status_text(m.final_status),
                        m.final_candidates,
                        len(s.contract.get(m.diagnoser, [])), _num(s.floor_s),
                        s.floor.channel if s.floor is not None and not s.floor_absence else '',
                        s.floor_absence and f'no floor: {s.floor_absence}',
                        _num(s.over_floor(m)), '; '.join(m.notes)])
    return buf.getvalue()


FLOOR_GOAL = 1.5
"""The issue's goal: detection delay at most 1.5x the CUSUM floor."""


def _floor_text(s: ScenarioScore) -> str:
    if s.floor_absence:
        return f'no floor ({s.floor_absence})'
    return f'{s.floor.floor_s:.2f} ({s.floor.channel})'


def _ratio(x: float) -> str:
    return '—' if not math.isfinite(x) else f'{x:.1f}x'


def _num(x: float) -> str:
    return '' if math.isnan(x) else repr(float(x))


def _mean(xs: Sequence[float]) -> str:
    return _t(sum(xs) / len(xs)) if xs else '—'


def isolation_text(m: Metrics) -> str:
    """The isolation outcome as the per-scenario table prints it."""
    if m.isolation is None:
        return '—'
    if m.isolation is Isolation.CORRECT_IN_GROUP:
        return f'correct in a group of {m.group_size}'
    return m.isolation.value


def summary_rows(scores: Sequence[ScenarioScore]) -> List[Dict[str, str]]:
    """Per diagnoser over the set: detections, false positives/negatives, the isolation
    outcomes of the fault runs, mean times."""
    names: List[str] = []
    for s in scores:
        names += [m.diagnoser for m in s.metrics if m.diagnoser not in names]
    rows = []
    for name in names:
        ms = [m for s in scores for m in s.metrics if m.diagnoser == name]
        faulty = [m for m in ms if not m.nominal]
        n = len(faulty)
        det = [m.detection_time_s for m in faulty if m.detected]
        iso = [m.isolation_time_s for m in faulty if math.isfinite(m.isolation_time_s)]
        settle = [m.settling_time_s for m in faulty if math.isfinite(m.settling_time_s)]
        ce = [m.classification_error for m in ms if math.isfinite(m.classification_error)]
        by = {o: [m for m in faulty if m.isolation is o] for o in Isolation}
        groups = by[Isolation.CORRECT_IN_GROUP]
        problems = sum(len(s.contract.get(name, [])) for s in scores)
        ratios = [s.over_floor(m) for s in scores for m in s.metrics
                  if m.diagnoser == name and math.isfinite(s.over_floor(m))]
        rows.append({
            'diagnoser': name,
            'detected': f'{len(det)}/{n}',
            'false positives': str(sum(m.false_positives for m in ms)),
            'false negatives': str(sum(m.false_negative for m in faulty)),
            'mean detection time, s': _mean(det),
            'correct-unique': f'{len(by[Isolation.CORRECT_UNIQUE])}/{n}',
            'correct-in-group (mean size)': f'{len(groups)}/{n}' + (
                f' ({sum(m.group_size for m in groups) / len(groups):.1f})' if groups else ''),
            'wrong': f'{len(by[Isolation.WRONG])}/{n}',
            'none': f'{len(by[Isolation.NONE])}/{n}',
            'mean isolation time, s': _mean(iso),
            'mean settling time, s': _mean(settle),
            'mean classification error': f'{sum(ce) / len(ce):.3f}' if ce else '—',
            'detections within 1.5x the CUSUM floor (of those with a floor)':
                f'{sum(r <= FLOOR_GOAL for r in ratios)}/{len(ratios)}' if ratios else '—',
            'contract problems': str(problems),
        })
    return rows


def _table(rows: Sequence[Dict[str, str]]) -> List[str]:
    if not rows:
        return ['(none)']
    keys = list(rows[0])
    out = ['| ' + ' | '.join(keys) + ' |', '|' + '---|' * len(keys)]
    out += ['| ' + ' | '.join(str(r[k]).replace('|', '/') for k in keys) + ' |' for r in rows]
    return out


def markdown(set_name: str, description: str, scores: Sequence[ScenarioScore],
             costs: Sequence[ProcessCost] = (), pngs: Optional[Dict[str, str]] = None,
             controller_follows: Optional[str] = None, engine: str = 'graph') -> str:
    """The scorecard. ``controller_follows``: the diagnosers the locomotion controller
    acted on in the scored runs (said in the report; None: not a live run, e.g. bags).
    ``engine``: how the runs were stepped ('graph', or 'inprocess': the costs are then
    each diagnoser's core alone, without its node's middleware share)."""
    lines = [f"# DX scorecard — scenario set '{set_name}'", '']
    if description:
        lines += [description, '']
    if controller_follows is not None:
        who = controller_follows.strip() or 'all'
        lines += [('The locomotion controller acted on no diagnosis in these runs '
                   '(`--lc-diagnosers none`): no diagnoser changed the plant, so no score '
                   'depends on which others were in the graph.') if who == 'none' else
                  (f'The locomotion controller acted on the diagnoses of: {who} '
                   f'(`--lc-diagnosers {who}`): those diagnoses changed the plant that every '
                   'diagnoser scored here observed.'), '']
    lines += ['Times in s after the injection (the earliest onset), at the stamp of the '
              'message that announced them. Isolation, of the diagnosis in force at the end: '
              'correct-unique (exactly the truth), correct-in-group (the truth among more '
              'candidates), wrong, none (not isolated); isolation time = first message from '
              'which the truth stays among the candidates of ISOLATED/IDENTIFIED messages; '
              'settling time = first message from which the set is exactly the truth; '
              'classification error = weighted Hamming distance of the final candidates to '
              'the truth; identification error = relative magnitude error of the estimate in '
              'force against the truth at the same instant (time mean from the '
              'identification to the end of the run, at the end, and at onset + 50 s); CUSUM '
              "floor = Lorden's delay for the fault's step on the best channel at one false "
              'alarm per 10 h (det. / floor: goal <= 1.5x; "no floor" when it is not finite '
              'or ends after the run, counted neither within nor beyond). See '
              'k11_dx/docs/SCORECARD.md.', '', '## Per diagnoser', '']
    lines += _table(summary_rows(scores))
    if costs:
        lines += ['', '## Cost per process (DXC: CPU and memory)', '']
        if engine == 'inprocess':
            lines += ['The runs were stepped by the in-process engine (`--engine inprocess`, '
                      "the same records as the graph): the CPU is each diagnoser's core alone, "
                      "without its node's share of the middleware; memory is not measured per "
                      'core.', '']
        lines += _table([{'process': c.label, 'command': f'`{c.command}`',
                          'runs': str(c.runs), 'mean CPU per run, s': _t(c.mean_cpu_s),
                          'CPU per simulated hour, s': _t(c.cpu_per_sim_hour_s),
                          'peak memory, MB': _t(c.max_peak_mb)} for c in costs])
    lines += ['', '## Per scenario', '']
    rows = []
    for s in scores:
        for m in s.metrics:
            rows.append({
                'scenario': s.scenario, 'truth': truth_text(s.truth), 'diagnoser': m.diagnoser,
                'detection': 'FN' if m.false_negative else _t(m.detection_time_s),
                'CUSUM floor': _floor_text(s),
                'det. / floor': _ratio(s.over_floor(m)),
                'FP': str(m.false_positives), 'isolation': _t(m.isolation_time_s),
                'settling': _t(m.settling_time_s),
                'isolated as': isolation_text(m),
                'identification': _t(m.identification_time_s),
                'class. error': '—' if math.isnan(m.classification_error)
                else f'{m.classification_error:.3f}',
                'ident. error mean': _pct(m.identification_error_mean),
                'ident. error final': _pct(m.identification_error_final),
                'ident. error @50 s': _pct(m.identification_error_50s),
                'final': _status_text(m.final_status)
                + (f': {m.final_candidates}' if m.final_candidates else ''),
                'contract': str(len(s.contract.get(m.diagnoser, []))),
            })
    lines += _table(rows)
    problems = [(s.scenario, d, line) for s in scores for d, ls in s.contract.items()
                for line in ls]
    run_problems = [(s.scenario, line) for s in scores for line in s.run_problems]
    if problems or run_problems:
        lines += ['', '## Problems', '']
        lines += [f'- {sc}: run: {line}' for sc, line in run_problems]
        lines += [f'- {sc}: diagnoser `{d}`: {line}' for sc, d, line in problems]
    if pngs:
        lines += ['', '## Timing diagrams', '']
        lines += [f'![{sc}]({png})' for sc, png in pngs.items()]
    return '\n'.join(lines) + '\n'


def timing_diagram(path: str, scenario: str, truth: Sequence[FaultInjection],
                   records_by_diagnoser: Dict[str, Sequence[DiagnosisRecord]],
                   end_s: float) -> None:
    """One PNG: per diagnoser three lanes (DETECTED, ISOLATED, IDENTIFIED), filled while
    its status is at least that; a red line at each onset."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    names = sorted(records_by_diagnoser)
    onsets = sorted({f.onset_time_s for f in truth})
    last = max([end_s] + [r.stamp_s for rs in records_by_diagnoser.values() for r in rs
                          if math.isfinite(r.stamp_s)] + [0.0])
    lo = max(0.0, (onsets[0] if onsets else 0.0) - 20.0)
    # Whole run on the left, the seconds after the injection magnified on the right
    # (sub-second detection differences vanish at the scale of the run).
    fig, axes = plt.subplots(1, 2, figsize=(11, 1.0 + 0.9 * max(1, len(names))), sharey=True,
                             gridspec_kw={'width_ratios': [2, 1]})
    colors = ('#f2b134', '#4d9de0', '#3bb273')
    yticks, ylabels = [], []
    for i, name in enumerate(names):
        base = (len(names) - 1 - i) * 4
        recs = [r for r in records_by_diagnoser[name] if math.isfinite(r.stamp_s)]
        for level in (DiagnosisStatus.DETECTED, DiagnosisStatus.ISOLATED,
                      DiagnosisStatus.IDENTIFIED):
            y = base + level - 1
            spans = []
            for k, r in enumerate(recs):
                final = k + 1 == len(recs)
                width = (last if final else recs[k + 1].stamp_s) - r.stamp_s
                if r.status >= level and (width > 0.0 or final):
                    spans.append((r.stamp_s, max(width, 0.05)))  # a last-instant one shows
            for ax in axes:
                ax.broken_barh(spans, (y + 0.1, 0.8), facecolors=colors[level - 1])
            yticks.append(y + 0.5)
            ylabels.append(f'{name}: {level.name}')
    zoom_lo = (onsets[0] if onsets else 0.0) - 2.0
    for ax, (x0, x1) in zip(axes, ((lo, max(last, lo + 1.0)),
                                   (max(0.0, zoom_lo), max(0.0, zoom_lo) + 12.0))):
        for t in onsets:
            ax.axvline(t, color='red', lw=1.5)
        ax.set_xlim(x0, x1)
        ax.grid(axis='x', alpha=0.3)
    axes[0].set_yticks(yticks, ylabels, fontsize=8)
    axes[0].set_xlabel('simulated time, s (red: injection)')
    axes[1].set_xlabel('the first seconds after the injection, s')
    fig.suptitle(f'{scenario}: {truth_text(truth)}', fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
