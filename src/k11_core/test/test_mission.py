"""Mission loader validation and the reference mission's constraints (paper §8)."""
import itertools

import pytest
import yaml

from k11_core.mission import (
    REFERENCE_MISSION_PATH,
    MissionError,
    Waypoint,
    load_mission,
    load_reference_mission,
    mission_from_dict,
    path_length_m,
    shortest_open_tour,
)

PAPER_REWARDS = {1: 40, 2: 50, 3: 30, 4: 20, 5: 60, 6: 40, 7: 100, 8: 50, 9: 30, 10: 60}
PAPER_REDUCED_PLAN = (1, 6, 3, 5, 2, 8, 10, 7)


def brute_force_tour(mission, ids):
    return min(path_length_m(mission, order) for order in itertools.permutations(ids))


def test_reference_mission_has_the_paper_rewards_and_w0_at_origin():
    m = load_reference_mission()
    assert m.rewards == PAPER_REWARDS
    assert (m.start.id, m.start.x_m, m.start.y_m) == (0, 0.0, 0.0)
    assert m.cruise_speed_m_s == 0.5


def test_reference_tour_length_is_between_6_9_and_8_2_km():
    m = load_reference_mission()
    length, order = shortest_open_tour(m)
    assert 6900.0 < length < 8200.0, length
    assert sorted(order) == list(range(1, 11))
    assert path_length_m(m, order) == pytest.approx(length)
    # The YAML comment states the figure; keep it honest.
    with open(REFERENCE_MISSION_PATH) as fh:
        assert f'{length:.0f} m' in fh.read()


def test_dropping_4_and_9_gives_the_papers_reduced_plan_within_6_9_km():
    m = load_reference_mission()
    length, order = shortest_open_tour(m, [i for i in m.ids if i not in (4, 9)])
    assert order == PAPER_REDUCED_PLAN and length < 6900.0
    # Any other subset losing at most the same reward (50) does not fit in 6.9 km.
    for k in range(1, 4):
        for dropped in itertools.combinations(m.ids, k):
            if set(dropped) == {4, 9} or sum(PAPER_REWARDS[i] for i in dropped) > 50:
                continue
            rest = [i for i in m.ids if i not in dropped]
            assert shortest_open_tour(m, rest)[0] > 6900.0, dropped


def test_held_karp_matches_brute_force_on_subsets():
    m = load_reference_mission()
    for ids in ([1, 2, 3, 4, 5, 6], [7, 9, 10, 2, 4], [3], []):
        length, order = shortest_open_tour(m, ids)
        expected = brute_force_tour(m, ids) if ids else 0.0
        assert length == pytest.approx(expected)
        assert sorted(order) == sorted(ids)


def good_dict():
    return {'name': 't', 'start': {'id': 0, 'x_m': 0.0, 'y_m': 0.0},
            'waypoints': [{'id': 1, 'x_m': 3.0, 'y_m': 4.0, 'reward': 5}]}


@pytest.mark.parametrize('mutate, needle', [
    (lambda d: d['waypoints'].append(dict(d['waypoints'][0])), 'repeats id 1'),
    (lambda d: d['waypoints'][0].update(x_m=float('nan')), 'x_m'),
    (lambda d: d['waypoints'][0].update(reward=-1), 'reward'),
    (lambda d: d['waypoints'][0].pop('reward'), 'missing'),
    (lambda d: d['waypoints'][0].update(colour='red'), 'unknown key'),
    (lambda d: d['waypoints'][0].update(id=1.5), 'integer'),
    (lambda d: d.update(waypoints=[]), 'non-empty'),
    (lambda d: d.update(cruise_speed_m_s=0.0), 'cruise_speed_m_s'),
    (lambda d: d.update(gps_origin={'latitude_deg': 95.0, 'longitude_deg': 0.0}), 'out of range'),
    (lambda d: d['start'].update(reward=3), 'no reward'),
])
def test_loader_rejects_bad_missions_with_reason(mutate, needle):
    d = good_dict()
    mutate(d)
    with pytest.raises(MissionError, match=needle):
        mission_from_dict(d)


def test_load_mission_file_round_trip(tmp_path):
    d = good_dict()
    d['gps_origin'] = {'latitude_deg': 37.4, 'longitude_deg': -122.0}
    path = tmp_path / 'm.yaml'
    path.write_text(yaml.safe_dump(d))
    m = load_mission(str(path))
    assert m.waypoint(1) == Waypoint(1, 3.0, 4.0, 5.0)
    assert m.gps_origin.latitude_deg == 37.4 and m.gps_origin.altitude_m == 0.0
    assert path_length_m(m, [1]) == pytest.approx(5.0)
    with pytest.raises(KeyError, match='no waypoint 7'):
        m.waypoint(7)
    (tmp_path / 'bad.yaml').write_text('waypoints: [unclosed')
    with pytest.raises(MissionError, match='YAML'):
        load_mission(str(tmp_path / 'bad.yaml'))
