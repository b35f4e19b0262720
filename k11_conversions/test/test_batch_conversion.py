"""SensorsBatch <-> SensorReadings: lossless, in order, malformed batches refused whole."""
import math

import numpy as np
import pytest

from k11_conversions.convert import (
    batch_bus_power,
    batch_msg_to_readings,
    sensors_batch_msg,
    time_to_seconds,
)
from k11_core.rover import Simulator
from k11_core.types import ARRAY_FIELDS, SCALAR_FIELDS


def _readings(n=20):
    sim = Simulator(seed=3)
    out, commands = [], []
    for k in range(n):
        out.append(sim.sensors())
        command = np.array([1.0, 1.1, 0.9, 1.0]) * (k % 3)
        commands.append(command)
        sim.step(command, 0.05)
    out[n // 2].gps_latitude_deg = math.nan  # "no reading" must survive the round trip
    return out, commands


def test_round_trip_keeps_every_sample_field_and_command():
    readings, commands = _readings()
    msg = sensors_batch_msg(readings, commands)
    assert msg.count == 20 and time_to_seconds(msg.header.stamp) == pytest.approx(
        readings[-1].stamp_s, abs=1e-9)
    back, cmds = batch_msg_to_readings(msg)
    assert len(back) == 20
    for a, b in zip(readings, back):
        assert a.stamp_s == b.stamp_s
        for name in SCALAR_FIELDS:
            x, y = getattr(a, name), getattr(b, name)
            assert (math.isnan(x) and math.isnan(y)) or x == y, name
        for name in ARRAY_FIELDS:
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    np.testing.assert_array_equal(cmds, np.array(commands))
    assert math.isnan(back[10].gps_latitude_deg)


def test_unknown_commands_are_nan_and_an_empty_batch_is_valid():
    readings, _ = _readings(3)
    _, cmds = batch_msg_to_readings(sensors_batch_msg(readings))
    assert cmds.shape == (3, 4) and np.all(np.isnan(cmds))
    empty, cmds = batch_msg_to_readings(sensors_batch_msg([]))
    assert empty == [] and cmds.shape == (0, 4)


def test_a_field_of_the_wrong_length_is_refused_naming_it():
    readings, commands = _readings(5)
    msg = sensors_batch_msg(readings, commands)
    msg.cell_voltage_v = msg.cell_voltage_v[:-1]
    with pytest.raises(ValueError, match='cell_voltage_v'):
        batch_msg_to_readings(msg)
    msg = sensors_batch_msg(readings, commands)
    msg.count = 6
    with pytest.raises(ValueError, match='count 6'):
        batch_msg_to_readings(msg)


def test_bus_power_of_a_batch_is_that_of_its_readings():
    readings, commands = _readings()
    readings[5].bus_current_a = math.nan           # a missing channel stays missing
    stamps, power = batch_bus_power(sensors_batch_msg(readings, commands))
    assert list(stamps) == [r.stamp_s for r in readings]
    for r, p in zip(readings, power):
        v = np.asarray(r.cell_voltage_v)
        expected = r.bus_current_a * 0.5 * (v[:12].sum() + v[12:].sum())
        assert (math.isnan(p) and math.isnan(expected)) or p == pytest.approx(expected, rel=1e-12)
    bad = sensors_batch_msg(readings, commands)
    bad.cell_voltage_v = bad.cell_voltage_v[:-1]
    with pytest.raises(ValueError, match='cell_voltage_v'):
        batch_bus_power(bad)
