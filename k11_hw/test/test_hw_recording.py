"""Record/replay of raw CAN traffic (candump .log and .asc) through the bridge (ROS-free)."""
import time

import can
import numpy as np
import pytest
from hw_helpers import random_reading, unique_channel

from k11_hw.bridge import BridgeConfig, BridgeCore
from k11_hw.protocol import K11Protocol
from k11_hw.recording import (
    BusRecorder,
    log_time_span,
    read_log,
    replay_into_bridge,
    replay_to_bus,
    write_log,
)

PROTO = K11Protocol()


def _traffic(n_cycles, rng, t0=1000.0):
    """n_cycles of all sensor frames, 50 ms apart, with the readings they carry."""
    frames, readings = [], []
    counters = {}
    for k in range(n_cycles):
        reading = random_reading(rng)
        readings.append(reading)
        cycle = PROTO.encode_sensor_frames(reading, commanded_speed_rad_s=[0.0] * 4,
                                           controller_mode=[1] * 4, controller_flags=[0] * 4,
                                           counters=counters)
        for j, msg in enumerate(cycle):
            msg.timestamp = t0 + 0.05 * k + 1e-4 * j
            msg.channel = 'can0'
            frames.append(msg)
        for name in PROTO.sensor_frame_names():
            counters[name] = (counters.get(name, 0) + PROTO.frames_per_cycle(name)) % 256
    return frames, readings


@pytest.mark.parametrize('suffix', ['.log', '.asc'])
def test_replay_a_field_log_through_the_bridge(tmp_path, suffix):
    frames, readings = _traffic(40, np.random.default_rng(5))
    junk = can.Message(timestamp=frames[10].timestamp, arbitration_id=0x7AB, data=b'\1\2',
                       is_extended_id=False, channel='can0')
    path = tmp_path / f'field{suffix}'
    assert write_log(path, frames[:10] + [junk] + frames[10:]) == len(frames) + 1
    first, last, n = log_time_span(path)
    assert n == len(frames) + 1 and last - first == pytest.approx(frames[-1].timestamp - 1000.0,
                                                                  abs=1e-3)
    core = BridgeCore(BridgeConfig(interface='virtual', phone_enabled=False))
    samples = replay_into_bridge(path, core, sample_period_s=0.05, sample_phase_s=0.025)
    assert len(samples) == 40
    res = PROTO.field_resolution()
    # Sample k, taken 25 ms into cycle k, holds cycle k's values.
    for k in (3, 20, 38):
        got, want = samples[k], readings[k]
        for name, step in res.items():
            assert np.all(np.abs(np.atleast_1d(getattr(got, name)) -
                                 np.atleast_1d(getattr(want, name))) <= step / 2 + 1e-6), name
    assert core.counters['malformed_unknown_id'] == 1
    assert core.counters['frames_decoded'] == len(frames)
    assert core.counters['frames_lost_by_counter'] == 0


def test_live_recording_and_realtime_replay_onto_a_bus(tmp_path):
    channel = unique_channel()
    path = tmp_path / 'live.log'
    device = can.Bus(interface='virtual', channel=channel)
    core = BridgeCore(BridgeConfig(interface='virtual', channel=channel, phone_enabled=False,
                                   record_path=str(path)))
    core.open()
    frames, _ = _traffic(5, np.random.default_rng(1))
    for msg in frames:
        device.send(msg)
    core.poll(now_s=1.0)
    core.command_wheels([0.0] * 4, 1.0)       # 4 set-point frames, recorded as Tx
    core.close()
    device.shutdown()
    recorded = list(read_log(path))
    assert len(recorded) == len(frames) + 4
    assert [m.arbitration_id for m in recorded[:len(frames)]] == \
        [m.arbitration_id for m in frames]
    assert [m.is_rx for m in recorded[-4:]] == [False] * 4   # the set-points, marked Tx
    # A field log with its own timing (0.2 s), replayed in real time onto a fresh bus into a
    # second bridge; the Tx frames of the log (the old bridge's set-points) are left out.
    field_log = tmp_path / 'field.log'
    tx = recorded[-4:]
    for k, msg in enumerate(tx):
        msg.timestamp = frames[-1].timestamp + 0.001 * (k + 1)
    write_log(field_log, frames + tx)
    channel2 = unique_channel()
    player = can.Bus(interface='virtual', channel=channel2)
    core2 = BridgeCore(BridgeConfig(interface='virtual', channel=channel2, phone_enabled=False))
    core2.open()
    tap = can.Bus(interface='virtual', channel=channel2)
    recorder = BusRecorder(tap, tmp_path / 'copy.asc')
    t0 = time.perf_counter()
    sent = replay_to_bus(field_log, player, realtime=True)
    wall = time.perf_counter() - t0
    core2.poll(now_s=2.0)
    assert sent == len(frames)
    assert core2.counters['frames_decoded'] == len(frames)
    assert core2.counters['command_frames_seen'] == 0
    assert core2.counters['frames_lost_by_counter'] == 0
    first, last, _ = log_time_span(field_log)
    assert wall >= 0.8 * (frames[-1].timestamp - frames[0].timestamp)   # paced like the field
    time.sleep(0.1)
    recorder.stop()
    tap.shutdown()
    assert len(list(read_log(tmp_path / 'copy.asc'))) == sent
    core2.close()
    player.shutdown()
