"""k11_conversions without a graph: time stamps, parameter tables, QoS, counts."""
import math

import pytest
import rclpy
from builtin_interfaces.msg import Time
from rclpy.qos import QoSDurabilityPolicy, QoSReliabilityPolicy

from k11_conversions import topics
from k11_conversions.convert import (
    msg_to_sensors,
    seconds_to_time,
    sensors_to_msg,
    time_to_seconds,
)
from k11_conversions.params import (
    Param,
    ParameterError,
    declare_parameters,
    parameter_table_markdown,
)
from k11_conversions.sync import counts_fields
from k11_core.types import SensorReading


@pytest.mark.parametrize('t_s, sec, nanosec', [(0.0, 0, 0), (1.5, 1, 500_000_000),
                                               (2.9999999999, 3, 0), (-1.0, 0, 0),
                                               (math.nan, 0, 0), (math.inf, 0, 0)])
def test_seconds_to_time_rounds_and_refuses_non_finite(t_s, sec, nanosec):
    stamp = seconds_to_time(t_s)
    assert (stamp.sec, stamp.nanosec) == (sec, nanosec)
    assert time_to_seconds(Time(sec=sec, nanosec=nanosec)) == pytest.approx(sec + nanosec * 1e-9)


def test_sensors_round_trip_keeps_nan_as_no_reading():
    reading = SensorReading(stamp_s=12.25)
    reading.bus_current_a = 1.5
    back = msg_to_sensors(sensors_to_msg(reading))
    assert back.stamp_s == 12.25 and back.bus_current_a == 1.5
    assert math.isnan(back.gps_latitude_deg) and back.cell_voltage_v.shape == (24,)


@pytest.fixture
def node():
    context = rclpy.Context()
    rclpy.init(context=context, args=['--ros-args', '-p', 'gain:=7.5'])
    n = rclpy.create_node('k11_glue_test', context=context)
    yield n
    n.destroy_node()
    rclpy.try_shutdown(context=context)


def test_declare_parameters_reads_overrides_and_checks_ranges(node):
    table = (Param('gain', 1.0, 'A gain', (0.0, 10.0)), Param('mode', 'a', 'A mode',
                                                               choices=('a', 'b')))
    values = declare_parameters(node, table)
    assert values == {'gain': 7.5, 'mode': 'a'}
    descriptor = node.describe_parameter('gain')
    assert descriptor.floating_point_range[0].to_value == 10.0 and descriptor.read_only
    assert '| `gain` | `1.0` | A gain. Range [0.0, 10.0]. |' in parameter_table_markdown(table)


def test_out_of_range_and_unknown_parameters_name_themselves():
    for args, table, needle in (
            (['-p', 'gain:=70.0'], (Param('gain', 1.0, 'g', (0.0, 10.0)),), "'gain'.*70.0"),
            (['-p', 'gian:=1.0'], (Param('gain', 1.0, 'g', (0.0, 10.0)),), 'gian')):
        context = rclpy.Context()
        rclpy.init(context=context, args=['--ros-args', *args])
        try:
            n = rclpy.create_node('k11_glue_bad', context=context)
            with pytest.raises(ParameterError, match=needle):
                declare_parameters(n, table)
            n.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)


def test_qos_profiles_of_readers_match_their_writers():
    # A reader requesting more than the writer offers would never match.
    assert topics.LATCHED_READER_QOS.durability == topics.LATCHED_QOS.durability
    assert topics.LATCHED_READER_QOS.depth > topics.LATCHED_QOS.depth
    assert topics.SYNC_READER_QOS.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL
    assert topics.MIRROR_RELIABLE_QOS.reliability == QoSReliabilityPolicy.RELIABLE
    assert topics.MIRROR_QOS.reliability == QoSReliabilityPolicy.BEST_EFFORT
    assert len({topics.SENSORS, topics.SENSORS_BATCH, topics.SYNC_BLOCK, topics.SYNC_ACK,
                topics.PLAN, topics.DIAGNOSIS, topics.PROGNOSIS}) == 7


def test_counts_fields_are_sorted_pairs():
    names, counts = counts_fields({'/b': 2, '/a': 1})
    assert names == ['/a', '/b'] and counts == [1, 2]
