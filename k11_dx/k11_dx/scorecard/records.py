"""The recorded Diagnosis stream of a run: one JSON object a line (``diagnoses.jsonl``).

``tools/run_mission.py`` writes one line per ``/k11/diagnosis`` message, in the order
the recorder received them; NaN and zero (= "not yet") times are ``null``. A line
that cannot be read becomes a problem line of the scorecard, never an exception.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple

from ..core import DETECTED, IDENTIFIED, ISOLATED, NOMINAL, STATUS_NAMES  # noqa: F401 (re-exported)

FILE_NAME = 'diagnoses.jsonl'


@dataclass(frozen=True)
class CandidateRecord:
    fault_id: str
    weight: float
    magnitude: float = math.nan
    magnitude_std: float = math.nan


@dataclass(frozen=True)
class DiagnosisRecord:
    """One Diagnosis message as received (times in s of the sensor clock; NaN = not set)."""

    diagnoser: str
    stamp_s: float
    status: int
    detection_time_s: float = math.nan
    isolation_time_s: float = math.nan
    candidates: Tuple[CandidateRecord, ...] = field(default_factory=tuple)

    @property
    def status_name(self) -> str:
        return STATUS_NAMES[self.status] if 0 <= self.status < 4 else f'status {self.status}'

    def candidate_ids(self) -> frozenset:
        return frozenset(c.fault_id for c in self.candidates)


def _num(value: Any) -> float:
    """JSON number or null -> float (null -> NaN); anything else raises ValueError."""
    if value is None:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f'expected a number or null, got {value!r}')
    return float(value)


def _time(t_s: float) -> Optional[float]:
    """A time for JSON: NaN, and the message's zero time ("not yet"), as null."""
    return None if not math.isfinite(t_s) or t_s <= 0.0 else t_s


def _float(x: float) -> Optional[float]:
    return x if math.isfinite(x) else None


def to_json(rec: DiagnosisRecord) -> str:
    """One line; round-trips through ``from_json`` (zero/NaN times come back NaN)."""
    return json.dumps({
        'diagnoser': rec.diagnoser, 'stamp_s': rec.stamp_s, 'status': rec.status,
        'detection_time_s': _time(rec.detection_time_s),
        'isolation_time_s': _time(rec.isolation_time_s),
        'candidates': [{'fault_id': c.fault_id, 'weight': _float(c.weight),
                        'magnitude': _float(c.magnitude),
                        'magnitude_std': _float(c.magnitude_std)} for c in rec.candidates],
    }, sort_keys=True, allow_nan=False)


def from_json(line: str) -> DiagnosisRecord:
    """Parse one line; ValueError naming what is wrong."""
    try:
        data = json.loads(line)
    except json.JSONDecodeError as exc:
        raise ValueError(f'not JSON: {exc}') from None
    if not isinstance(data, dict):
        raise ValueError('not a JSON object')
    try:
        cands = []
        for c in data.get('candidates') or []:
            cands.append(CandidateRecord(str(c['fault_id']), _num(c.get('weight')),
                                         _num(c.get('magnitude')), _num(c.get('magnitude_std'))))
        status = data['status']
        if isinstance(status, bool) or not isinstance(status, int):
            raise ValueError(f'status must be an integer, got {status!r}')
        return DiagnosisRecord(str(data['diagnoser']), _num(data['stamp_s']), status,
                               _num(data.get('detection_time_s')),
                               _num(data.get('isolation_time_s')), tuple(cands))
    except KeyError as exc:
        raise ValueError(f'missing key {exc}') from None
    except (TypeError, AttributeError) as exc:
        raise ValueError(f'malformed: {exc}') from None


def load(path: str) -> Tuple[List[DiagnosisRecord], List[str]]:
    """(records, problems): a missing file is no records and one problem line."""
    records, problems = [], []
    try:
        with open(path, encoding='utf-8') as handle:
            lines = handle.read().splitlines()
    except OSError as exc:
        return [], [f'{path}: cannot read the recorded diagnoses: {exc}']
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            records.append(from_json(line))
        except ValueError as exc:
            problems.append(f'{path}:{n}: unreadable diagnosis: {exc}')
    return records, problems


def by_diagnoser(records: Sequence[DiagnosisRecord]) -> Dict[str, List[DiagnosisRecord]]:
    """Records per diagnoser name, each list in arrival order."""
    out: Dict[str, List[DiagnosisRecord]] = {}
    for rec in records:
        out.setdefault(rec.diagnoser, []).append(rec)
    return out
