"""QED through the graph, one run per paper scenario (the paper's §8.1-8.3): the
simulator, the controller and qed_node as separate processes, scored by dx-score.
Goals: detection no later than the paper's QED, isolation within 2 s of onset,
magnitude within 5 % by onset + 50 s, no false positive, no contract problem; in the
friction scenario QED's own diagnosis switches the controller to the robust law
(``--lc-diagnosers qed``: dx-score's runs follow no diagnoser unless told)."""
import csv
import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.graph
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DX_SCORE = os.path.join(ROOT, 'tools', 'dx_score.py')

PAPER_DETECTION_S = {'parasitic_load': 0.4, 'motor_friction_bl': 0.15,
                     'cell_voltage_bias': 0.3}


@pytest.mark.parametrize('scenario', sorted(PAPER_DETECTION_S))
def test_qed_meets_the_paper_goals_through_the_graph(tmp_path, ros_domain_id, scenario):
    out = tmp_path / 'score'
    result = subprocess.run(
        [sys.executable, DX_SCORE, '--set', 'paper', '--only', scenario, '--max-sim-time',
         '105', '--dx', 'k11_dx', 'qed_node', '--out', str(out), '--lc-diagnosers', 'qed',
         '--domain-id', str(ros_domain_id), '--engine', 'graph'],
        capture_output=True, text=True, timeout=400)
    assert result.returncode == 0, result.stdout + result.stderr
    row = next(csv.DictReader((out / 'scorecard.csv').open()))
    assert row['diagnoser'] == 'qed'
    assert row['false_positives'] == '0' and row['false_negative'] == '0'
    assert row['contract_problems'] == '0', result.stdout
    assert float(row['detection_time_s']) <= PAPER_DETECTION_S[scenario]
    assert float(row['isolation_time_s']) <= 2.0
    assert float(row['identification_error_50s']) <= 0.05, row
    assert row['final_status'] == 'IDENTIFIED', row
    if scenario == 'motor_friction_bl':
        log = (out / 'runs' / scenario / 'logs' / 'sim_lc.log').read_text()
        assert "controller friction_robust (from {'BL': 'qed'})" in log, log[-3000:]
