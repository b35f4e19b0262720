"""Probability Collectives: reproducible with a seed, optimal on small instances."""
import numpy as np

from k11_dm.exhaustive import solve_exhaustive
from k11_dm.pc import heuristic, solve_pc
from k11_dm.problem import LegCosts, Problem, random_problem


class SpeedTradeModel:
    """Slower legs cost less energy and more time; the fastest level heats (health)."""

    def leg_costs(self, a, b, speeds, mult, turn):
        d = np.hypot(*(np.asarray(b) - np.asarray(a)).T)
        sp = np.asarray(speeds, float)
        e = d[:, None] * mult[:, None] * (30.0 + 40.0 * sp[None, :]) + 100.0 * turn[:, None]
        t = d[:, None] / sp[None, :] + 5.0 * turn[:, None]
        h = t * np.where(sp > 0.45, 1.0 / 4000.0, 0.0)[None, :]
        return LegCosts(e, t, h)


def test_same_seed_same_result_other_seed_runs_too():
    pr = random_problem(14, 3, speeds_m_s=(0.3, 0.5), budget_fraction=0.35,
                        cost_model=SpeedTradeModel(), time_limit_s=9000.0)
    inst = pr.instance()
    a = solve_pc(inst, seed=7, max_iter=8)
    b = solve_pc(inst, seed=7, max_iter=8)
    assert a.best == b.best and a.history == b.history and a.evaluations == b.evaluations
    c = solve_pc(inst, seed=8, max_iter=8)
    assert c.best.feasible and a.best.feasible


def test_pc_finds_the_exhaustive_optimum_on_small_instances():
    hits = 0
    cases = 0
    for seed in range(8):
        n = 5 + seed % 3
        pr = random_problem(n, 100 + seed, speeds_m_s=(0.3, 0.5), budget_fraction=0.45,
                            side_m=1000.0, cost_model=SpeedTradeModel(),
                            time_limit_s=4000.0 if seed % 2 else float('inf'))
        if seed % 3 == 1:
            pr = Problem(pr.goals, pr.budget, speeds_m_s=(0.3, 0.5),
                         cost_model=SpeedTradeModel(), end_xy=(-100.0, 300.0))
        inst = pr.instance()
        ref = solve_exhaustive(inst).best
        got = solve_pc(inst, seed=seed, max_iter=15).best
        assert got.feasible
        assert got.reward <= ref.reward + 1e-9
        cases += 1
        hits += abs(got.reward - ref.reward) < 1e-9
    assert hits == cases


def test_heuristic_is_feasible_and_deterministic():
    pr = random_problem(12, 5, budget_fraction=0.3)
    inst = pr.instance()
    h1, h2 = heuristic(inst), heuristic(inst)
    assert h1 == h2 and h1.feasible and h1.reward > 0
    assert np.isclose(inst.evaluate(h1.order, h1.speed_idx).energy_j, h1.energy_j)
