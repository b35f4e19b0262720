"""PeriodicGate keeps decimated streams on one grid despite accumulated rounding."""
import pytest

from k11_core.timing import PeriodicGate


def test_gate_opens_once_per_period_on_the_grid_even_with_drifting_sample_times():
    gate = PeriodicGate(1.0)
    t, opened = 0.0, []
    for _ in range(20 * 5000):          # 5000 s of 0.05 s steps, summed like a simulator
        if gate.due(t):
            opened.append(t)
        t += 0.05
    assert len(opened) == 5000
    assert all(abs(o - round(o)) < 1e-6 for o in opened), 'every opening is on t = k s'


def test_zero_period_opens_always_and_bad_period_is_refused():
    gate = PeriodicGate(0.0)
    assert gate.due(0.0) and gate.due(0.0)
    with pytest.raises(ValueError, match='period_s'):
        PeriodicGate(-1.0)
