"""The OP benchmark reader on real files of ../shared/op_benchmarks."""
import math
import os

import pytest

from k11_dm.exact import solve_exact
from k11_dm.op_bench import gap_percent, instances, read_best_known, read_op

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', '..',
                                     'shared', 'op_benchmarks'))
FILE = os.path.join(ROOT, 'tsiligirides', 'set-2', 'tsiligirides_problem_2_budget_15.txt')


def test_read_one_real_file():
    op = read_op(FILE)
    assert op.tmax == 15.0
    assert op.points.shape == (21, 3)
    assert op.points[0].tolist() == [4.6, 7.1, 0.0] and op.points[1].tolist() == [5.0, 5.6, 0.0]
    pr = op.problem()
    assert pr.end_xy == (5.0, 5.6) and len(pr.goals) == 19 and pr.goals[0].id == 2
    inst = pr.instance()
    assert inst.fixed_end and inst.limits[0] == 15.0
    assert inst.leg[inst.n, inst.n, 0, 0] == pytest.approx(math.hypot(0.4, 1.5))


def test_best_known_and_exact_score_on_that_file():
    best = read_best_known(os.path.join(ROOT, 'best_known.csv'))
    b, status = best[('tsiligirides/set-2', 'tsiligirides_problem_2_budget_15.txt')]
    assert status == 'optimal_certified'
    r = solve_exact(read_op(FILE).problem().instance())
    assert r.proven and r.best.feasible
    assert r.best.reward == b
    assert gap_percent(r.best.reward, b) == 0.0
    assert gap_percent(90.0, 120.0) == pytest.approx(25.0)


def test_instances_and_bad_files(tmp_path):
    got = list(instances(ROOT, ['tsiligirides/set-2'], per_set=3))
    assert len(got) == 3 and all(g[1] > 0 for g in got)
    p = tmp_path / 'bad.txt'
    p.write_text('15 1\n1 2 0\n3 x 0\n')
    with pytest.raises(ValueError, match='line 3'):
        read_op(str(p))
    p.write_text('15 2\n1 2 0\n3 4 0\n')
    with pytest.raises(ValueError, match='P = 2'):
        read_op(str(p))
    with pytest.raises(ValueError, match='set'):
        list(instances(ROOT, ['nope']))
