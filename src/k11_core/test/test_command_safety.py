"""k11_core.command_safety: the wheel-command safety of the bridge and the simulator (pure)."""
import math

import numpy as np
import pytest

from k11_core.command_safety import CommandDecision, CommandSafety, SafetyLimits

DT = 0.05   # the simulator's step


def _safety(**kw):
    kw.setdefault('max_speed_rad_s', 3.0)
    kw.setdefault('max_accel_rad_s2', 2.0)
    kw.setdefault('watchdog_timeout_s', 0.5)
    return CommandSafety(SafetyLimits(**kw))


def test_defaults_match_the_k11_controller_timeout():
    # 0.5 s: the motor controllers' own command timeout (k11_hw/dbc/k11.dbc MC_Command_*);
    # k11_hw/test checks the DBC text against this default.
    limits = SafetyLimits()
    assert limits.watchdog_timeout_s == 0.5
    assert (limits.max_speed_rad_s, limits.max_accel_rad_s2, limits.max_step_dt_s) == \
        (8.0, 4.0, 0.1)
    assert CommandSafety().limits == limits
    for name in ('max_speed_rad_s', 'max_accel_rad_s2', 'watchdog_timeout_s', 'max_step_dt_s'):
        for bad in (0.0, -1.0, math.nan):
            with pytest.raises(ValueError, match=name):
                SafetyLimits(**{name: bad})
    SafetyLimits(max_accel_rad_s2=math.inf)     # inf = no acceleration limit


@pytest.mark.parametrize('bad', [
    [math.nan, 0.0, 0.0, 0.0], [0.0, math.inf, 0.0, 0.0], [0.0, 0.0, -math.inf, 0.0],
    [1.0, 2.0], [1.0] * 5, [], None, 'fast', [1.0, 'x', 0.0, 0.0], [[1.0, 2.0], [3.0]]])
def test_refused_commands_keep_the_target_and_do_not_feed_the_watchdog(bad):
    s = _safety()
    good = s.command([1.0, -1.0, 0.5, 0.0], 0.0)
    assert good.accepted and good.reason == ''
    s.step(0.0)
    decision = s.command(bad, 0.3)
    assert isinstance(decision, CommandDecision)
    assert not decision.accepted and decision.reason.startswith('refused: ')
    np.testing.assert_array_equal(decision.target_rad_s, [1.0, -1.0, 0.5, 0.0])
    np.testing.assert_array_equal(s.target_rad_s, [1.0, -1.0, 0.5, 0.0])
    assert s.refused == 1 and s.last_command_s == 0.0
    # Not fed: 0.5 s after the last *good* command (0.0) the output is zero, although a
    # (bad) command came at 0.3 s.
    assert not s.check_watchdog(0.5)
    np.testing.assert_array_equal(s.step(0.55), np.zeros(4))
    assert s.watchdog_tripped and s.watchdog_trips == 1


def test_clamp_beyond_the_speed_limit():
    s = _safety(max_speed_rad_s=3.0)
    d = s.command([5.0, -5.0, 3.0, -2.9], 0.0)
    assert d.accepted and 'clamped' in d.reason and s.clamped == 1
    np.testing.assert_array_equal(d.target_rad_s, [3.0, -3.0, 3.0, -2.9])
    np.testing.assert_array_equal(s.target_rad_s, [3.0, -3.0, 3.0, -2.9])
    assert s.command([1.0] * 4, 0.05).reason == '' and s.clamped == 1


def test_acceleration_limit_per_step():
    s = _safety(max_accel_rad_s2=2.0, max_speed_rad_s=3.0)
    outs = []
    for k in range(0, 12):                        # a command every step, as from the LC
        s.command([3.0, -3.0, 0.05, 0.0], DT * k)
        outs.append(s.step(DT * k))
    # First step: dt = 0, nothing moves. Then at most 2 rad/s^2 * 0.05 s = 0.1 rad/s per step.
    np.testing.assert_array_equal(outs[0], np.zeros(4))
    diffs = np.diff(np.vstack(outs), axis=0)
    assert np.all(np.abs(diffs) <= 0.1 + 1e-12)
    np.testing.assert_allclose(diffs[:, 0], 0.1)
    np.testing.assert_allclose(diffs[:, 1], -0.1)
    np.testing.assert_allclose(outs[1][2], 0.05)         # a small step is not limited
    np.testing.assert_allclose(outs[-1], [1.1, -1.1, 0.05, 0.0])
    assert s.accel_limited == 12            # every step, the first (dt = 0) included
    # A long gap credits at most max_step_dt_s (0.1 s) at once; time going back: nothing.
    s.command([3.0, -3.0, 0.05, 0.0], 0.95)          # 0.4 s after the last step
    before = s.output_rad_s
    np.testing.assert_allclose(s.step(0.95) - before, [0.2, -0.2, 0.0, 0.0])
    np.testing.assert_array_equal(s.step(0.90), s.output_rad_s)
    # Down as well as up, and no limit at all with inf.
    s.command([0.0] * 4, 0.95)
    assert s.step(0.95)[0] == pytest.approx(1.3 - 0.1)    # dt from the 0.90 step
    free = _safety(max_accel_rad_s2=math.inf)
    free.command([2.0] * 4, 0.0)
    np.testing.assert_array_equal(free.step(0.0), [2.0] * 4)   # even at dt = 0 (no inf*0 NaN)
    np.testing.assert_array_equal(free.step(DT), [2.0] * 4)


def test_watchdog_trips_after_the_timeout_zeroes_output_and_recovers():
    s = _safety(max_accel_rad_s2=100.0, watchdog_timeout_s=0.5)
    # Before the first command: idle (tripped, zero), not counted as a trip.
    np.testing.assert_array_equal(s.step(0.0), np.zeros(4))
    assert s.watchdog_tripped and s.watchdog_trips == 0 and not s.pop_watchdog_trip()
    # The simulator's use: one step every 0.05 s of simulated time, a command now and then.
    t, k, trips, outputs = 0.0, 0, [], []
    while k < 40:
        t = k * DT
        if k <= 10:
            d = s.command([2.0, 2.0, -2.0, 1.0], t)         # commands until t = 0.5 s
            assert d.accepted
        outputs.append(s.step(t))
        if s.pop_watchdog_trip():
            trips.append(round(t, 3))
        k += 1
    # Last command at 0.5 s: still following at 1.0 s (exactly the timeout), zero at 1.05 s,
    # and the trip is reported once.
    np.testing.assert_allclose(outputs[20], [2.0, 2.0, -2.0, 1.0])
    np.testing.assert_array_equal(outputs[21], np.zeros(4))   # at once, not rate limited
    assert trips == [1.05] and s.watchdog_trips == 1 and s.watchdog_tripped
    assert all(np.all(o == 0) for o in outputs[21:])
    np.testing.assert_array_equal(s.target_rad_s, np.zeros(4))
    # Float rounding of a summed clock (a step 1e-12 s past the exact timeout) does not
    # trip a step early; the next step does.
    acc = _safety(watchdog_timeout_s=0.5)
    acc.command([1.0] * 4, 0.1 + DT)
    assert not acc.check_watchdog(0.15 + 0.5 + 1e-12)
    acc.step(0.15 + 0.5 + DT)
    assert acc.watchdog_tripped and acc.pop_watchdog_trip()
    # Recovery: a new valid command clears the trip; the output ramps up from zero.
    r = s.command([1.0] * 4, 2.0)
    assert r.accepted and not s.watchdog_tripped
    s.step(2.0)
    np.testing.assert_allclose(s.step(2.0 + DT), [1.0] * 4)   # 100 rad/s^2: one step
    assert not s.pop_watchdog_trip()
    # A second silence is a second trip, reported once more.
    for k in range(1, 12):
        s.step(2.0 + DT + k * DT)
    assert s.watchdog_trips == 2 and s.pop_watchdog_trip() and not s.pop_watchdog_trip()


def test_stop_zeroes_at_once_without_feeding_the_watchdog():
    s = _safety(max_accel_rad_s2=100.0)
    s.command([3.0] * 4, 0.0)
    s.step(0.0)
    s.step(DT)
    assert np.all(s.output_rad_s == 3.0)
    np.testing.assert_array_equal(s.stop(0.1), np.zeros(4))
    np.testing.assert_array_equal(s.step(0.1), np.zeros(4))
    np.testing.assert_array_equal(s.target_rad_s, np.zeros(4))
    assert s.last_command_s == 0.0 and not s.watchdog_tripped
    assert s.step(0.55).tolist() == [0.0] * 4 and s.watchdog_trips == 1
    s.reset()
    assert s.watchdog_trips == 0 and s.last_command_s is None and s.refused == 0


def test_inputs_and_outputs_are_never_shared():
    s = _safety(max_speed_rad_s=3.0)
    cmd = np.array([5.0, -5.0, 1.0, 0.0])
    as_list = [5.0, -5.0, 1.0, 0.0]
    d = s.command(cmd, 0.0)
    s.command(as_list, 0.0)
    np.testing.assert_array_equal(cmd, [5.0, -5.0, 1.0, 0.0])     # not clamped in place
    assert as_list == [5.0, -5.0, 1.0, 0.0]
    nan_cmd = np.array([math.nan, 1.0, 1.0, 1.0])
    s.command(nan_cmd, 0.1)
    assert math.isnan(nan_cmd[0]) and nan_cmd[1] == 1.0
    # What comes out is a copy: changing it changes nothing inside.
    d.target_rad_s[:] = 99.0
    out = s.step(0.0)
    out[:] = 99.0
    s.target_rad_s[:] = 99.0
    s.output_rad_s[:] = 99.0
    np.testing.assert_array_equal(s.target_rad_s, [3.0, -3.0, 1.0, 0.0])
    assert np.all(s.output_rad_s == 0.0)
    # The accepted target does not alias the caller's array either.
    ok = np.array([1.0, 1.0, 1.0, 1.0])
    s.command(ok, 0.2)
    ok[:] = 2.5
    np.testing.assert_array_equal(s.target_rad_s, [1.0] * 4)


def test_non_finite_time_is_a_programming_error():
    s = _safety()
    for call in (lambda: s.command([0.0] * 4, math.nan), lambda: s.step(math.inf),
                 lambda: s.check_watchdog(math.nan), lambda: s.stop(math.nan)):
        with pytest.raises(ValueError, match='finite'):
            call()
    assert s.last_command_s is None


def test_counters():
    s = _safety()
    s.command([9.0] * 4, 0.0)
    s.command([math.nan] * 4, 0.0)
    s.step(0.0)
    s.step(DT)
    s.step(1.0)
    # accel_limited_steps: the first step (dt = 0) and the next one held the output back.
    assert dict(s.counters()) == {'commands_refused': 1, 'commands_clamped': 1,
                                  'accel_limited_steps': 2, 'watchdog_trips': 1}
