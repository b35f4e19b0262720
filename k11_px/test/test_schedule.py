"""When predictions start and when they are published (schedule.PredictionScheduler)."""
import math

import pytest

from k11_px.schedule import PredictionScheduler


def test_periodic_predictions_start_on_the_period_one_at_a_time():
    s = PredictionScheduler(period_s=60.0, publish_delay_s=5.0)
    assert s.start_due(1.0) == 'period'            # the first one at once
    s.started(1.0, 'period')
    assert s.start_due(70.0) is None               # one in flight
    assert not s.publish_due(5.0) and s.publish_due(6.0)
    s.finished()
    assert s.start_due(60.0) is None and s.start_due(61.0) == 'period'


def test_triggers_start_the_next_prediction_even_mid_period_and_are_kept_while_busy():
    s = PredictionScheduler(period_s=300.0)
    s.started(0.0, 'period')
    s.trigger('diagnosis')
    s.trigger('plan')
    s.trigger('diagnosis')
    assert s.start_due(3.0) is None                # busy: kept for later
    s.finished()
    assert s.start_due(4.0) == 'diagnosis+plan'
    s.started(4.0, 'diagnosis+plan')
    s.finished()
    assert s.start_due(5.0) is None                # consumed


def test_bad_settings_and_misuse_are_refused():
    for kwargs in ({'period_s': 0.0}, {'period_s': math.nan}, {'publish_delay_s': -1.0}):
        with pytest.raises(ValueError):
            PredictionScheduler(**kwargs)
    s = PredictionScheduler()
    s.started(0.0, 'period')
    with pytest.raises(RuntimeError):
        s.started(1.0, 'period')
