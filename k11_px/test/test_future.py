"""Future use: plan -> wheel-command schedule (ROS-free)."""
import math

import numpy as np
import pytest

from k11_core.lc.follower import FollowerParams
from k11_core.rover import layout as LY
from k11_core.rover.batch import BatchSimulator
from k11_core.rover.params import RoverParameters
from k11_core.rover.scenario import straight_command
from k11_px.estimate import RoverEstimate
from k11_px.future import (
    future_use_from_estimate,
    held_future_use,
    plan_future_use,
    turn_command,
    turn_rate_rad_s,
)

P = RoverParameters.default()


def test_schedule_durations_and_turns():
    fu = plan_future_use(P, (0.0, 0.0, 0.0), [(100.0, 0.0), (100.0, 50.0)], [0.5, 0.25])
    kinds = [s.kind for s in fu.segments]
    assert kinds == ['straight', 'turn', 'straight']        # already facing the first leg
    assert fu.segments[0].duration_s == pytest.approx(100.0 / 0.5)
    assert fu.segments[2].duration_s == pytest.approx(50.0 / 0.25)
    rate = turn_rate_rad_s(P, FollowerParams().max_turn_side_speed_m_s)
    assert fu.segments[1].duration_s == pytest.approx((math.pi / 2) / rate)
    assert fu.distance_m == pytest.approx(150.0)
    assert fu.nominal_duration_s == pytest.approx(sum(s.duration_s for s in fu.segments))
    np.testing.assert_allclose(fu.segments[0].command_rad_s, 0.5 / P.wheel_radius_m)
    turn = fu.segments[1].command_rad_s       # left turn: left wheels back, right forward
    assert turn[0] < 0 < turn[1] and turn[2] < 0 < turn[3]
    side = FollowerParams().max_turn_side_speed_m_s / P.wheel_radius_m
    np.testing.assert_allclose(np.abs(turn), side)
    np.testing.assert_array_equal(fu.after_command_rad_s, np.zeros(4))
    assert not fu.held


def test_right_turn_and_wrap():
    # heading 170 deg, target at -170 deg: a 20 deg left turn through +-180, not 340 deg
    fu = plan_future_use(P, (0.0, 0.0, math.radians(170)),
                         [(-100.0, -100.0 * math.tan(math.radians(10)))], [0.4])
    turn = fu.segments[0]
    rate = turn_rate_rad_s(P, FollowerParams().max_turn_side_speed_m_s)
    assert turn.kind == 'turn'
    assert turn.duration_s == pytest.approx(math.radians(20) / rate, rel=1e-9)
    assert turn.command_rad_s[0] < 0          # counter-clockwise
    fu2 = plan_future_use(P, (0.0, 0.0, 0.0), [(0.0, -10.0)], [0.4])
    assert fu2.segments[0].command_rad_s[0] > 0   # clockwise: left wheels forward


def test_robust_law_unequal_under_friction():
    factors = [1.0, 1.0, 10.0, 1.0]
    fu = plan_future_use(P, (0.0, 0.0, 0.0), [(50.0, 0.0)], [0.5], 'friction_robust', factors)
    cmd = fu.segments[0].command_rad_s
    assert cmd[2] != pytest.approx(cmd[0])                # BL reweighted against FL
    assert 0.5 * (cmd[0] + cmd[2]) == pytest.approx(0.5 / P.wheel_radius_m)  # side mean kept
    np.testing.assert_allclose(cmd, straight_command(P, 0.5, factors, True))
    prop = plan_future_use(P, (0.0, 0.0, 0.0), [(50.0, 0.0)], [0.5], 'proportional', factors)
    np.testing.assert_allclose(prop.segments[0].command_rad_s, 0.5 / P.wheel_radius_m)
    turn = turn_command(P, 1.0, 'friction_robust', factors)
    assert turn[2] != pytest.approx(turn[0])


def test_unknown_pose_and_empty_plan():
    fu = plan_future_use(P, (math.nan, math.nan, math.nan), [(10.0, 0.0), (10.0, 20.0)],
                         [0.5, 0.5])
    assert [s.kind for s in fu.segments] == ['straight']   # first leg unknown, no turn
    assert fu.distance_m == pytest.approx(20.0)
    fu = plan_future_use(P, (0.0, 0.0, math.nan), [(0.0, 10.0)], [0.5])
    assert [s.kind for s in fu.segments] == ['straight']   # heading unknown: no first turn
    empty = plan_future_use(P, (0.0, 0.0, 0.0), [], [])
    assert empty.segments == () and empty.nominal_duration_s == 0.0 and empty.distance_m == 0


def test_held_and_from_estimate():
    cmd = straight_command(P, 0.3)
    held = held_future_use(cmd)
    assert held.held and held.segments == ()
    np.testing.assert_array_equal(held.after_command_rad_s, cmd)
    est = RoverEstimate.at_rest(P, wheel_speed_rad_s=np.full(4, 2.0), pose=(0.0, 0.0, 0.0),
                                controller='friction_robust',
                                friction_factor=np.array([1.0, 1.0, 10.0, 1.0]))
    np.testing.assert_array_equal(future_use_from_estimate(P, est).after_command_rad_s,
                                  np.full(4, 2.0))
    fu = future_use_from_estimate(P, est, [(30.0, 0.0)], [0.5])
    np.testing.assert_allclose(fu.segments[0].command_rad_s,
                               straight_command(P, 0.5, est.friction_factor, True))


def test_turn_rate_matches_the_model():
    cmd = turn_command(P, 1.0)
    bs = BatchSimulator(P, n=1, step_s=0.05, mech_substep_s=0.01)
    bs.step(cmd, 10.0)                      # spin up
    th0 = bs.X[0, LY.S_TH]
    bs.step(cmd, 10.0)
    measured = (bs.X[0, LY.S_TH] - th0) / 10.0
    predicted = turn_rate_rad_s(P, FollowerParams().max_turn_side_speed_m_s)
    assert measured == pytest.approx(predicted, rel=0.10)


@pytest.mark.parametrize('wp, sp, text', [
    ([(1.0, math.nan)], [0.5], 'waypoints[0]'),
    ([(1.0, 2.0), (3.0, 4.0)], [0.5], 'one leg speed'),
    ([(1.0, 2.0)], [0.0], 'leg_speed_m_s[0]'),
    ([(1.0, 2.0)], [5.0], 'leg_speed_m_s[0]'),
    ([1.0, 2.0, 3.0], [0.5], 'shape'),
])
def test_bad_plans(wp, sp, text):
    with pytest.raises(ValueError, match=text.replace('[', r'\[').replace(']', r'\]')):
        plan_future_use(P, (0.0, 0.0, 0.0), wp, sp)


def test_bad_arguments():
    with pytest.raises(ValueError, match='controller'):
        plan_future_use(P, (0.0, 0.0, 0.0), [(1.0, 0.0)], [0.5], 'pid')
    with pytest.raises(ValueError, match='friction_factors'):
        plan_future_use(P, (0.0, 0.0, 0.0), [(1.0, 0.0)], [0.5], 'friction_robust', [1, 1])
    with pytest.raises(ValueError, match='command_rad_s'):
        held_future_use([1.0, math.nan, 0.0, 0.0])
