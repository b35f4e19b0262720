"""The run timeline (k11_core.timeline): rows from the runner's records, in time order,
status changes only, and the figure."""
from k11_core.timeline import events, timeline_figure


def _diag(t, status, cands=()):
    return {'diagnoser': 'qed', 'stamp_s': t, 'status': status,
            'candidates': [{'fault_id': f, 'weight': w, 'magnitude': m} for f, w, m in cands]}


def test_rows_in_time_order_with_status_changes_only(tmp_path):
    diagnoses = [_diag(0.0, 0), _diag(50.2, 1, [('parasitic_load', 0.05, 0.08)]),
                 _diag(50.5, 1, [('parasitic_load', 0.1, 0.09)]),
                 _diag(50.9, 3, [('parasitic_load', 0.5, 0.096),
                                 ('parasitic_resistance', 0.5, 524.0)])]
    prognoses = [{'prognoser': 'px', 'prediction_time_s': 51.0, 'events': [
        {'event': 'battery_eod', 'percentiles': [5.0, 50.0, 95.0],
         'rul_percentiles_s': [12000.0, 13300.0, 14000.0]},
        {'event': 'winding_overtemp:BL', 'percentiles': [5.0, 50.0, 95.0],
         'rul_percentiles_s': [None, None, None]}]}]
    plans = [{'plan_id': 2, 'ids': [1, 6], 'planner': 'k11_dm/exact: x', 'stamp_s': 52.0}]
    rows = events([('parasitic_load', 0.1, 50.0)], diagnoses, prognoses, plans, [(1, 1855.4)])
    assert [r[0] for r in rows] == sorted(r[0] for r in rows)
    assert [r[2].split(':')[0] for r in rows if r[1] == 'dx qed'] == ['DETECTED', 'IDENTIFIED']
    assert rows[0] == (50.0, 'fault', 'parasitic_load 0.1 injected')
    assert (51.0, 'px px', 'battery_eod at 13351 s (p50)') in rows
    assert rows[-1] == (1855.4, 'waypoint', 'w1 reached')
    png = timeline_figure(str(tmp_path / 't.png'), 'test', rows, 2000.0)
    assert open(png, 'rb').read()[:4] == b'\x89PNG'
