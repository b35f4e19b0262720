"""k11_sim in blocks mode (the sync point) and its command safety, as real processes."""

import pytest

from k11_conversions import topics
from k11_conversions.convert import (
    batch_msg_to_readings,
    seconds_to_time,
    time_to_seconds,
    wheel_command_msg,
)
from k11_conversions.sync import counts_fields
from k11_msgs.msg import GroundTruth, SensorsBatch, SyncAck, SyncBlock, WheelCommand

pytestmark = pytest.mark.graph


def _ack(pub, index, end_s, counts=None, name='k11_test'):
    msg = SyncAck(participant=name, index=index)
    msg.header.stamp = seconds_to_time(end_s)
    msg.topics, msg.published_counts = counts_fields(counts or {})
    msg.input_topics = [topics.SENSORS_BATCH]
    pub.publish(msg)


def test_blocks_wait_for_every_participant_and_carry_each_sample_once(start_node, probe):
    sim = start_node('k11_sim', 'sim_node', {'time_mode': 'blocks', 'sync_participants':
                                             'k11_test', 'truth_rate_hz': 1.0})
    blocks = probe.collect(SyncBlock, topics.SYNC_BLOCK, topics.SYNC_READER_QOS)
    batches = probe.collect(SensorsBatch, topics.SENSORS_BATCH, topics.BATCH_QOS)
    ack = probe.node.create_publisher(SyncAck, topics.SYNC_ACK, topics.SYNC_QOS)
    assert probe.spin_until(lambda: blocks), sim.output()
    assert blocks[-1].index == 0 and list(blocks[-1].participants) == ['k11_test']
    probe.spin_for(1.0)
    assert len(blocks) == 1 and not batches, 'the simulator must hold until block 0 is acked'
    _ack(ack, 0, 0.0)
    assert probe.spin_until(lambda: len(blocks) >= 2 and batches), sim.output()
    probe.spin_for(1.0)
    assert len(blocks) == 2 and len(batches) == 1, 'one block per ack, no more'
    first = blocks[1]
    assert first.index == 1 and time_to_seconds(first.header.stamp) == pytest.approx(1.0)
    totals = dict(zip(first.topics, first.published_counts))
    assert totals[topics.SENSORS_BATCH] == 1 and topics.SENSORS not in totals, \
        'nobody subscribes to /k11/sensors: it is not published (counts say so)'
    readings, commands = batch_msg_to_readings(batches[0])
    stamps = [r.stamp_s for r in readings]
    assert stamps == pytest.approx([0.05 * k for k in range(20)], abs=1e-9)
    _ack(ack, 1, 1.0)
    assert probe.spin_until(lambda: len(batches) >= 2), sim.output()
    readings2, _ = batch_msg_to_readings(batches[1])
    assert readings2[0].stamp_s == pytest.approx(1.0) and len(readings2) == 20


def test_a_command_is_held_only_for_the_motor_controller_timeout(start_node, probe):
    sim = start_node('k11_sim', 'sim_node', {'time_mode': 'scaled', 'time_scale': 20.0,
                                             'truth_rate_hz': 20.0})
    truth = probe.collect(GroundTruth, topics.GROUND_TRUTH, topics.STREAM_QOS)
    pub = probe.node.create_publisher(WheelCommand, topics.WHEEL_CMD, topics.COMMAND_QOS)
    assert probe.spin_until(lambda: pub.get_subscription_count() > 0 and truth), sim.output()
    pub.publish(wheel_command_msg([3.0] * 4, 0.0, 'test/once'))
    assert probe.spin_until(lambda: 'no wheel command for 0.5 s' in sim.output(), 30), \
        sim.output()
    import re
    t_trip = float(re.search(r'no wheel command for 0.5 s at t=([\d.]+) s', sim.output()).group(1))
    moving = [time_to_seconds(m.header.stamp) for m in truth if max(m.wheel_speed_rad_s) > 0.1]
    assert moving, 'the command was never applied'
    # Zeroed 0.5 s of simulated time after the command arrived (the wheels start
    # turning within a step or two of it), not held for ever.
    assert 0.3 <= t_trip - moving[0] <= 0.6, (t_trip, moving[0])
    probe.spin_for(1.5)
    last = truth[-1]
    assert time_to_seconds(last.header.stamp) > t_trip + 1.0
    assert max(abs(w) for w in last.wheel_speed_rad_s) < 0.05, \
        f'wheels still turning after the timeout: {list(last.wheel_speed_rad_s)}'
    assert sim.proc.poll() is None
