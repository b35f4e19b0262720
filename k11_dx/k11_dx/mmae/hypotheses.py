"""Hypothesis bookkeeping: a Bayesian posterior over a bank's hypotheses.

Each bank has 'nominal', its fault hypotheses and 'unknown'. Per sample every
hypothesis's filter gives the log-likelihood of the new measurement (its innovation);
'unknown' explains the leader's innovation with an inflated covariance (nothing in the
bank fits). Log-weights are floored so a hypothesis can always come back (switching),
and one sample's evidence is capped so a single outlier decides nothing.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence, Tuple

import numpy as np

NOMINAL = 'nominal'
UNKNOWN = 'unknown'


@dataclass(frozen=True)
class Hypothesis:
    """One hypothesis of a bank: its name and the catalogue fault ids it asserts."""

    name: str
    fault_ids: Tuple[str, ...] = ()


def unknown_log_likelihood(mahalanobis: float, log_det_2pi_s: float, dim: int,
                           kappa: float) -> float:
    """ln N(nu; 0, kappa^2 S) from the leader's nu^T S^-1 nu and ln det(2 pi S)."""
    return -0.5 * (mahalanobis / (kappa * kappa) + log_det_2pi_s) - dim * np.log(kappa)


class HypothesisBank:
    """Log-weights over hypotheses with a floor and a per-sample evidence cap."""

    def __init__(self, hypotheses: Sequence[Hypothesis], prior_fault_weight: float,
                 log_floor: float, max_step: float):
        self.hypotheses = tuple(hypotheses)
        self.names = tuple(h.name for h in self.hypotheses)
        self.index = {n: i for i, n in enumerate(self.names)}
        n = len(self.hypotheses)
        w = np.full(n, prior_fault_weight)
        w[self.index[NOMINAL]] = max(1.0 - prior_fault_weight * (n - 1), 1e-12)
        self.log_w = np.log(w)
        self._prior_log_w = self.log_w.copy()
        self.log_floor = float(log_floor)
        self.max_step = float(max_step)

    def reset_to_prior(self) -> None:
        """Forget the evidence gathered so far (the weights go back to the prior)."""
        self.log_w = self._prior_log_w.copy()

    def update(self, log_lik: np.ndarray) -> None:
        """Bayes' rule with the floor; NaN entries (no evidence) change nothing."""
        ll = np.array(log_lik, dtype=float)
        fin = np.isfinite(ll)
        if not fin.any():
            return
        lead = int(np.argmax(self.log_w))
        ref = ll[lead] if fin[lead] else ll[fin].max()
        ll -= ref
        ll[~fin] = 0.0
        np.clip(ll, -self.max_step, self.max_step, out=ll)
        lw = self.log_w + ll
        lw -= lw.max()
        lw -= math.log(np.exp(lw).sum())
        np.maximum(lw, self.log_floor, out=lw)
        lw -= math.log(np.exp(lw).sum())
        self.log_w = lw

    @property
    def weights(self) -> np.ndarray:
        return np.exp(self.log_w)

    def leader(self) -> int:
        return int(np.argmax(self.log_w))

    def weight(self, name: str) -> float:
        return float(np.exp(self.log_w[self.index[name]]))
