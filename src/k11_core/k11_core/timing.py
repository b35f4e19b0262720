"""Decimation of sampled streams on a fixed time grid."""
import math


class PeriodicGate:
    """True once per period of a sampled clock, on the grid t = k * period.

    Streams decimated with the same period (ground truth in the simulator, the
    controller's odometry mirror, a recorder) then carry the same stamps and can
    be joined. Sample times that accumulate rounding error (a sum of 0.05 s steps)
    are snapped with a 1 us tolerance, so the gate never slips a sample late.
    A period of 0 opens for every sample.
    """

    TOLERANCE_S = 1e-6

    def __init__(self, period_s: float) -> None:
        if not math.isfinite(period_s) or period_s < 0.0:
            raise ValueError(f'period_s must be finite and >= 0, got {period_s}')
        self.period_s = float(period_s)
        self._last_index = None

    def due(self, t_s: float) -> bool:
        if self.period_s == 0.0:
            return True
        index = math.floor((t_s + self.TOLERANCE_S) / self.period_s)
        if index == self._last_index:
            return False
        self._last_index = index
        return True
