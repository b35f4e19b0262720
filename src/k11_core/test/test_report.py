"""Run records: summary figures, persistence, the mission picture."""
import math

import numpy as np
import pytest

from k11_core.report import (
    SAMPLE_COLUMNS,
    RunRecord,
    compare_runs,
    plot_run,
    samples_row,
    summarize,
    summary_text,
)


def synthetic_record(n=101):
    t = np.linspace(0.0, 100.0, n)
    rows = []
    for k, tk in enumerate(t):
        values = {c: 0.0 for c in SAMPLE_COLUMNS}
        values.update(t_s=tk, x_m=0.5 * tk, y_m=0.0, est_x_m=0.5 * tk + 1.0, est_y_m=0.0,
                      theta_rad=0.0, est_theta_rad=math.radians(1.0 if k % 2 else -3.0),
                      bus_voltage_v=48.0, bus_current_a=1.0, min_cell_voltage_v=4.0 - 0.001 * tk,
                      soc_a=0.6 - 0.001 * tk, soc_b=0.6 - 0.001 * tk,
                      winding_temp_BL_degc=25.0 + 0.2 * tk)
        rows.append(samples_row(values))
    return RunRecord(scenario='synthetic', controller='auto',
                     waypoints=[(1, 20.0, 0.0, 40.0), (2, 50.0, 0.0, 60.0), (3, 0.0, 90.0, 10.0)],
                     plan=[1, 2, 3], cruise_speed_m_s=0.5, samples=np.array(rows),
                     reached=[(1, 40.0), (2, 100.0)], end_reason='test', wall_time_s=2.0)


def test_summary_figures():
    m = summarize(synthetic_record())
    assert m.distance_m == pytest.approx(50.0)
    assert m.energy_wh == pytest.approx(48.0 * 1.0 * 100.0 / 3600.0)
    assert m.reward_collected == 100.0 and m.reward_available == 110.0
    assert m.position_error_median_m == pytest.approx(1.0)
    assert m.heading_error_max_deg == pytest.approx(3.0)
    assert m.max_winding_temp_degc == pytest.approx(45.0)
    assert m.final_soc == pytest.approx(0.5)
    text = summary_text(synthetic_record())
    assert 'reward 100 of 110' in text and '2/3' in text and '50x real time' in text


def test_save_load_round_trip(tmp_path):
    rec = synthetic_record()
    path = tmp_path / 'run.npz'
    rec.save(str(path))
    back = RunRecord.load(str(path))
    np.testing.assert_array_equal(back.samples, rec.samples)
    assert back.reached == rec.reached and back.waypoints == rec.waypoints
    assert compare_runs([rec, back]).count('| synthetic |') == 2


def test_mission_picture_is_written(tmp_path):
    path = tmp_path / 'mission.png'
    plot_run(synthetic_record(), str(path))
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and path.stat().st_size > 20000


def test_empty_record_and_missing_columns_are_refused():
    rec = synthetic_record()
    rec.samples = rec.samples[:0]
    with pytest.raises(ValueError, match='no samples'):
        summarize(rec)
    with pytest.raises(KeyError, match='missing columns'):
        samples_row({'t_s': 0.0})
