"""DXC metrics on hand-built diagnosis sequences (ROS-free)."""
import math

import pytest

from k11_core.faults import FaultInjection, Progression
from k11_dx.scorecard import records as rec
from k11_dx.scorecard.metrics import classification_error, score, score_all

C = rec.CandidateRecord
PL = FaultInjection('parasitic_load', 0.1, 50.0)
FRICTION = FaultInjection('motor_friction:BL', 10.0, 50.0)
BIAS = FaultInjection('sensor_bias:bus_current', -0.1, 50.0)


def d(stamp, status, cands=(), det=math.nan, iso=math.nan):
    return rec.DiagnosisRecord('x', stamp, status, det, iso, tuple(cands))


def test_detection_isolation_identification_times_are_measured_from_the_onset():
    seq = [d(0.0, 0),
           d(50.4, 1, [C('parasitic_load', 0.5), C('sensor_bias:bus_current', 0.5)], 50.4),
           d(51.2, 1, [C('parasitic_load', 0.5), C('sensor_bias:bus_current', 0.5)], 50.4),
           d(76.15, 2, [C('parasitic_load', 1.0)], 50.4, 76.15),
           d(80.0, 3, [C('parasitic_load', 1.0, 0.127, 0.01)], 50.4, 76.15),
           d(100.0, 3, [C('parasitic_load', 1.0, 0.103, 0.01)], 50.4, 76.15)]
    m = score('x', 's', seq, [PL])
    assert m.detection_time_s == pytest.approx(0.4)
    assert m.isolation_time_s == pytest.approx(26.15)  # last change of the set: 76.15 s
    assert m.identification_time_s == pytest.approx(30.0)
    assert m.false_positives == 0 and not m.false_negative
    assert m.classification_error == 0.0
    assert m.identification_error == pytest.approx(0.03)  # |0.103 - 0.1| / 0.1
    assert m.identification_error_50s == pytest.approx(0.03)  # last by 100 s is the same
    assert m.final_candidates == 'parasitic_load (1.00)'


def test_a_detection_before_the_onset_is_a_false_positive_and_none_after_is_a_miss():
    seq = [d(0.0, 0), d(10.0, 1, [C('parasitic_load', 1.0)], 10.0), d(20.0, 0),
           d(30.0, 1, [C('parasitic_load', 1.0)], 30.0), d(40.0, 0)]
    m = score('x', 's', seq, [PL])
    assert m.false_positives == 2
    assert m.false_negative and math.isnan(m.detection_time_s)
    assert m.classification_error == 1.0  # empty final set against one true fault


def test_any_detection_in_a_nominal_run_is_a_false_positive():
    seq = [d(0.0, 0), d(120.0, 1, [C('parasitic_load', 1.0)], 120.0)]
    m = score('x', 'nominal', seq, [])
    assert m.nominal and m.false_positives == 1 and not m.false_negative
    assert m.classification_error == 1.0
    quiet = score('x', 'nominal', [d(0.0, 0)], [])
    assert quiet.false_positives == 0 and quiet.classification_error == 0.0


def test_classification_error_is_the_weighted_hamming_distance():
    ambiguous = d(60.0, 1, [C('parasitic_load', 0.75), C('motor_friction:BL', 0.25)], 55.0)
    # 0.75 * |{pl} ^ {pl}| + 0.25 * |{fr} ^ {pl}| = 0.25 * 2
    assert classification_error(ambiguous, [PL]) == pytest.approx(0.5)
    wrong = d(60.0, 2, [C('motor_friction:BL', 1.0)], 55.0, 60.0)
    assert classification_error(wrong, [PL]) == pytest.approx(2.0)
    # A double fault: each candidate names one fault, so the best reachable is 1.
    both = d(60.0, 3, [C('parasitic_load', 0.5), C('sensor_bias:bus_current', 0.5)], 55, 60)
    assert classification_error(both, [PL, BIAS]) == pytest.approx(1.0)
    assert classification_error(None, [PL, BIAS]) == 2.0


def test_identification_error_is_relative_to_the_faults_size_and_follows_progression():
    m = score('x', 's', [d(60.0, 3, [C('motor_friction:BL', 1.0, 1.47)], 50.15, 50.25)],
              [FRICTION])
    assert m.identification_error == pytest.approx((10.0 - 1.47) / 9.0)  # healthy 1.0
    ramp = FaultInjection('parasitic_load', 0.5, 40.0, Progression.PROGRESSIVE, 0.005)
    # At 80 s the ramp is at 0.2 A: an estimate of 0.2 is exact, though the final is 0.5.
    m = score('x', 's', [d(80.0, 3, [C('parasitic_load', 1.0, 0.2)], 60.0, 70.0)], [ramp])
    assert m.identification_error == pytest.approx(0.0, abs=1e-12)
    missing = score('x', 's', [d(80.0, 2, [C('parasitic_load', 1.0)], 60.0, 70.0)], [PL])
    assert math.isinf(missing.identification_error)


def test_identification_by_onset_plus_50_s_uses_the_last_message_by_then():
    seq = [d(51.0, 3, [C('parasitic_load', 1.0, 0.127)], 50.5, 51.0),
           d(120.0, 3, [C('parasitic_load', 1.0, 0.1)], 50.5, 51.0)]
    m = score('x', 's', seq, [PL])
    assert m.identification_error_50s == pytest.approx(0.27)
    assert m.identification_error == pytest.approx(0.0)


def test_an_expected_diagnoser_that_published_nothing_is_scored_as_a_miss():
    out = score_all({'qed': [d(0.0, 0), d(51.0, 1, [C('parasitic_load', 1.0)], 51.0)]},
                    's', [PL], expected=['oracle'])
    assert [m.diagnoser for m in out] == ['oracle', 'qed']
    assert out[0].false_negative and 'published no Diagnosis' in out[0].notes
    assert out[1].detection_time_s == pytest.approx(1.0)


def test_records_round_trip_and_bad_lines_become_problems(tmp_path):
    r = rec.DiagnosisRecord('qed', 50.25, 3, 50.1, 50.25,
                            (C('parasitic_load', 1.0, 0.1, math.nan),))
    back = rec.from_json(rec.to_json(r))
    assert back.candidates[0].magnitude == 0.1 and math.isnan(back.candidates[0].magnitude_std)
    assert back.stamp_s == 50.25 and back.detection_time_s == 50.1
    path = tmp_path / 'diagnoses.jsonl'
    path.write_text(rec.to_json(r) + '\nnot json\n{"diagnoser": "q"}\n'
                    '{"diagnoser": "q", "stamp_s": "x", "status": 0}\n')
    records, problems = rec.load(str(path))
    assert len(records) == 1 and len(problems) == 3
    assert 'missing key' in problems[1] and 'expected a number' in problems[2]
    none, problems = rec.load(str(tmp_path / 'absent.jsonl'))
    assert none == [] and 'cannot read' in problems[0]
