"""The Diagnosis contract validator on hand-built streams (ROS-free): every broken rule
is a line, and nothing it is given makes it raise."""
import math

from k11_dx.scorecard.records import CandidateRecord as C
from k11_dx.scorecard.records import DiagnosisRecord
from k11_dx.scorecard.validator import MAX_LINES_PER_RULE, validate


def d(stamp, status, cands=(), det=math.nan, iso=math.nan, name='qed'):
    return DiagnosisRecord(name, stamp, status, det, iso, tuple(cands))


GOOD = [d(0.0, 0), d(50.4, 1, [C('parasitic_load', 0.6), C('sensor_bias:bus_current', 0.4)],
                     50.4),
        d(76.15, 2, [C('parasitic_load', 1.0)], 50.4, 76.15),
        d(80.0, 3, [C('parasitic_load', 1.0, 0.1, 0.01)], 50.4, 76.15)]


def one(stream, needle, **kw):
    lines = validate(stream, **kw)
    assert len(lines) == 1 and needle in lines[0], lines
    return lines[0]


def test_a_stream_that_keeps_the_contract_has_no_problem():
    assert validate(GOOD, sensor_rate_hz=20.0, run_end_s=150.0) == []


def test_weights_must_be_in_0_1_and_sum_to_1():
    one([d(50.0, 1, [C('parasitic_load', 0.5), C('motor_friction:BL', 0.4)], 50.0)],
        'weights sum to 0.9')
    one([d(50.0, 1, [C('parasitic_load', 1.5), C('motor_friction:BL', -0.5)], 50.0)],
        'not all in [0, 1]')
    one([d(50.0, 1, [C('parasitic_load', math.nan)], 50.0)], 'not all in [0, 1]')


def test_only_catalogue_fault_ids_each_once():
    one([d(50.0, 1, [C('motor_friction:XX', 1.0)], 50.0)], "'motor_friction:XX'")
    one([d(50.0, 1, [C('parasitic_load', 0.5), C('parasitic_load', 0.5)], 50.0)], 'twice')


def test_status_candidates_and_times_must_agree():
    one([d(10.0, 0, [C('parasitic_load', 1.0)])], 'NOMINAL with candidates')
    one([d(10.0, 0, det=5.0)], 'NOMINAL with a detection')
    one([d(10.0, 1, [C('parasitic_load', 1.0)])], 'without a detection time')
    one([d(10.0, 1, [C('parasitic_load', 1.0)], 5.0, 6.0)], 'DETECTED with an isolation')
    one([d(10.0, 2, [], 5.0, 6.0)], 'ISOLATED without candidates')
    one([d(10.0, 2, [C('parasitic_load', 1.0)], 5.0)], 'without an isolation time')
    one([d(10.0, 2, [C('parasitic_load', 1.0)], 7.0, 6.0)], 'detection time 7.000 s after')
    one([d(10.0, 2, [C('parasitic_load', 1.0)], 5.0, 12.0)], 'after the stamp')
    one([d(10.0, 3, [C('parasitic_load', 1.0)], 5.0, 6.0)], 'IDENTIFIED without any magnitude')
    one([d(10.0, 3, [C('parasitic_load', 1.0, -3.0)], 5.0, 6.0)], 'outside the allowed range')
    one([d(10.0, 3, [C('parasitic_load', 1.0, 0.1, -0.1)], 5.0, 6.0)], 'magnitude_std')
    one([d(10.0, 7)], 'status 7 is not 0..3')
    one([d(10.0, 0, name='')], 'empty diagnoser name')


def test_stamps_must_be_on_the_sensor_clock_and_not_go_back():
    one([d(50.03, 0)], 'not a sample time of the 20 Hz')
    assert validate([d(50.03, 0)], sensor_rate_hz=100.0) == []
    one([d(1.7e9, 0)], 'after the end of the run', sensor_rate_hz=20.0, run_end_s=150.0)
    one([d(math.nan, 0)], 'is not a time')
    one([d(60.0, 0), d(55.0, 0)], 'goes back from 60.000')
    # Nanosecond rounding of (sec, nanosec) stamps is not a fault.
    assert validate([d(50.050000001, 0)]) == []


def test_a_stream_broken_on_every_message_is_summarised_not_listed():
    stream = [d(10.0 + k, 0, [C('parasitic_load', 1.0)]) for k in range(20)]
    lines = validate(stream)
    assert len(lines) == MAX_LINES_PER_RULE + 1
    assert "rule 'nominal_candidates': 17 more message(s)" in lines[-1]
