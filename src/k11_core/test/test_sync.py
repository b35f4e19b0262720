"""k11_core.sync: the sync point's bookkeeping (no ROS)."""
import math

import pytest

from k11_core.sync import (
    BlockCoordinator,
    ParticipantGate,
    PublicationCounter,
    block_end_s,
    merge_counts,
)


def test_coordinator_waits_for_every_named_participant_and_ignores_stale_acks():
    c = BlockCoordinator(['k11_recorder', 'k11_dx'], 1.0)
    assert c.missing(0) == ['k11_recorder', 'k11_dx'] and not c.complete(0)
    assert c.record_ack('k11_dx', 0, {'/k11/diagnosis': 1})
    assert c.missing(0) == ['k11_recorder']
    assert c.record_ack('k11_recorder', 0, {'/k11/plan': 1, '/k11/mission_goals': 1})
    assert c.complete(0) and not c.complete(1)
    assert c.record_ack('k11_dx', 2, {'/k11/diagnosis': 3})
    assert not c.record_ack('k11_dx', 1, {'/k11/diagnosis': 2}), 'an older ack must not win'
    assert c.acked_index('k11_dx') == 2 and c.missing(2) == ['k11_recorder']


def test_totals_add_own_publications_and_every_ack_including_unlisted_ones():
    c = BlockCoordinator(['a'], 1.0)
    c.own.add('/k11/sensors_batch')
    c.own.add('/k11/sensors_batch')
    c.record_ack('a', 0, {'/k11/diagnosis': 2})
    c.record_ack('not_waited_for', 0, {'/k11/diagnosis': 1, '/k11/prognosis': 4})
    assert c.totals() == {'/k11/sensors_batch': 2, '/k11/diagnosis': 3, '/k11/prognosis': 4}
    assert c.missing(0) == [], 'only listed participants are waited for'


def test_coordinator_refuses_bad_configuration():
    with pytest.raises(ValueError, match='twice'):
        BlockCoordinator(['a', 'a'])
    with pytest.raises(ValueError, match='empty'):
        BlockCoordinator([''])
    with pytest.raises(ValueError, match='period'):
        BlockCoordinator(['a'], math.nan)


def test_gate_is_ready_only_when_every_subscribed_count_is_reached():
    g = ParticipantGate(('/k11/sensors_batch', '/k11/diagnosis'))
    assert not g.ready()
    assert g.on_block(1, 1.0, {'/k11/sensors_batch': 1, '/k11/diagnosis': 1, '/k11/plan': 9})
    assert g.lacking() == {'/k11/sensors_batch': (0, 1), '/k11/diagnosis': (0, 1)}
    g.on_message('/k11/sensors_batch')
    assert not g.ready() and g.lacking() == {'/k11/diagnosis': (0, 1)}
    g.on_message('/k11/diagnosis')
    assert g.ready(), 'topics it does not subscribe to (/k11/plan) are not waited for'
    assert g.take() == (1, 1.0)
    assert not g.ready() and g.handled_index == 1
    assert not g.on_block(1, 1.0, {}), 'a block already handled is not handled twice'


def test_gate_counts_messages_that_arrive_before_their_block():
    g = ParticipantGate(('/k11/sensors_batch',))
    g.on_message('/k11/sensors_batch')
    g.on_message('/k11/sensors_batch')
    g.on_block(2, 2.0, {'/k11/sensors_batch': 2})
    assert g.ready()


def test_counters_and_block_ends():
    p = PublicationCounter()
    p.add('/a')
    p.add('/a', 2)
    counts = p.counts()
    counts['/a'] = 99
    assert p.get('/a') == 3, 'counts() is a copy'
    assert merge_counts({'/a': 1}, {'/a': 2, '/b': 1}) == {'/a': 3, '/b': 1}
    assert block_end_s(3, 0.1) == 0.3 and block_end_s(0, 1.0) == 0.0


def test_gate_says_how_many_messages_of_each_topic_the_block_covers():
    gate = ParticipantGate(('/a', '/b'))
    assert gate.required() == {}
    gate.on_block(0, 1.0, {'/a': 2, '/b': 0, '/other': 5})
    assert gate.required() == {'/a': 2, '/b': 0}      # only the subscribed topics
    for _ in range(3):                                # one more than block 0 covers
        gate.on_message('/a')
    assert gate.ready() and gate.required() == {'/a': 2, '/b': 0}
    gate.take()
    assert gate.required() == {}
