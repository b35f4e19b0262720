"""The OP benchmark reader: on a small instance written here (always), and on real files
of ../shared/op_benchmarks (beside the repository, not part of it: those tests say so
and skip where the folder is absent, e.g. a CI clone elsewhere)."""
import math
import os

import pytest

from k11_dm.exact import solve_exact
from k11_dm.op_bench import gap_percent, instances, read_best_known, read_op

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', '..',
                                     'shared', 'op_benchmarks'))
FILE = os.path.join(ROOT, 'tsiligirides', 'set-2', 'tsiligirides_problem_2_budget_15.txt')
real = pytest.mark.skipif(not os.path.isfile(FILE), reason=(
    f'the public OP benchmarks ({ROOT}) sit beside the repository, not in it, and are not '
    'on this machine'))

# a 6-point instance in the benchmark format: Tmax P, then x y score (start, end, goals)
SMALL = '10 1\n0 0 0\n4 0 0\n1 1 10\n2 2 20\n3 -1 15\n6 6 50\n'


def _small_root(tmp_path):
    folder = tmp_path / 'tsiligirides' / 'set-2'
    folder.mkdir(parents=True)
    (folder / 'small.txt').write_text(SMALL)
    (tmp_path / 'best_known.csv').write_text(
        '# test\nset,file,best_known,status\ntsiligirides/set-2,small.txt,45,optimal\n')
    return tmp_path


def test_read_and_solve_a_small_instance(tmp_path):
    root = _small_root(tmp_path)
    op = read_op(str(root / 'tsiligirides' / 'set-2' / 'small.txt'))
    assert op.tmax == 10.0 and op.points.shape == (6, 3)
    pr = op.problem()
    assert pr.end_xy == (4.0, 0.0) and len(pr.goals) == 4
    r = solve_exact(pr.instance())
    # 0,0 -> (1,1) -> (2,2) -> (3,-1) -> 4,0: 1.414 + 1.414 + 3.162 + 1.414 = 7.4 <= 10;
    # the 50-point goal at (6, 6) needs 8.5 + 6.3 > 10
    assert r.proven and r.best.reward == 45.0
    got = list(instances(str(root), ['tsiligirides/set-2']))
    assert len(got) == 1 and got[0][1] == 45.0
    with pytest.raises(ValueError, match='set'):
        list(instances(str(root), ['nope']))


@real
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


@real
def test_best_known_and_exact_score_on_that_file():
    best = read_best_known(os.path.join(ROOT, 'best_known.csv'))
    b, status = best[('tsiligirides/set-2', 'tsiligirides_problem_2_budget_15.txt')]
    assert status == 'optimal_certified'
    r = solve_exact(read_op(FILE).problem().instance())
    assert r.proven and r.best.feasible
    assert r.best.reward == b
    assert gap_percent(r.best.reward, b) == 0.0
    assert gap_percent(90.0, 120.0) == pytest.approx(25.0)


@real
def test_instances_of_a_real_set():
    got = list(instances(ROOT, ['tsiligirides/set-2'], per_set=3))
    assert len(got) == 3 and all(g[1] > 0 for g in got)


def test_bad_files(tmp_path):
    p = tmp_path / 'bad.txt'
    p.write_text('15 1\n1 2 0\n3 x 0\n')
    with pytest.raises(ValueError, match='line 3'):
        read_op(str(p))
    p.write_text('15 2\n1 2 0\n3 4 0\n')
    with pytest.raises(ValueError, match='P = 2'):
        read_op(str(p))
