"""Compiled arithmetic of the pose EKF (``estimator.PoseEstimator``).

State s = [x, y, theta, v, omega] (5). Every measurement the estimator uses is one
state component (GPS x, y -> x, y; magnetometer -> theta; odometry -> v; gyro ->
omega), so H is a selection matrix and a stacked measurement is described by a
bit mask over the five state indices (bit k: state k is measured, value z_k).

The formulas are those of filterpy's ``ExtendedKalmanFilter`` (which the
estimator used before, and which the equivalence test still runs as a reference):

* predict:  x <- f(x) (unicycle, midpoint heading, eqs 7-9),
            P <- F P F' + Q,  Q = diag(q dt)
* update:   S = H P H' + R,  K = P H' S^-1,  x <- x + K y  (y: residual, heading wrapped),
            P <- (I - K H) P (I - K H)' + K R K'   (Joseph form, as filterpy)

with explicit loops over the few non-zero entries instead of 5x5 products with
H. A predict or update whose result is not finite leaves x and P unchanged.

Numba-compiled with cache=True (like the simulator's ``rover.kernels``) when
numba is importable; otherwise the same code runs as plain Python (slow).
"""
from __future__ import annotations

import math

import numpy as np

from .._jit import njit

N = 5
TH = 2                  # heading index (wrapped residual and state)
GPS_MASK = 0b00011      # x, y
MAG_MASK = 0b00100      # theta

# Bits of the value returned by ekf_step.
GPS_REJECTED = 1
MAG_REJECTED = 2
PREDICT_UNDONE = 4
UPDATE_UNDONE = 8

_PI = math.pi
_TWO_PI = 2.0 * math.pi


@njit
def wrap(a):
    """a wrapped to [-pi, pi): the same float operations as estimator.wrap_angle."""
    return (a + _PI) % _TWO_PI - _PI


@njit
def _eye(out):
    for i in range(N):
        for j in range(N):
            out[i, j] = 0.0
        out[i, i] = 1.0
    return out


@njit
def _store(x, P, xn, Pn):
    """x[:] = xn; P[:, :] = Pn (plain loops: cheaper to compile than slice assignment)."""
    for i in range(N):
        x[i] = xn[i]
        for j in range(N):
            P[i, j] = Pn[i, j]


@njit
def _all_finite(x, P):
    for i in range(N):
        if not math.isfinite(x[i]):
            return False
        for j in range(N):
            if not math.isfinite(P[i, j]):
                return False
    return True


@njit
def _invert(A, m, out):
    """out[:m, :m] = inverse of A[:m, :m] (Gauss-Jordan, partial pivoting; A is destroyed).

    Returns False when a pivot is zero or not finite (singular or non-finite matrix).
    """
    for i in range(m):
        for j in range(m):
            out[i, j] = 1.0 if i == j else 0.0
    for c in range(m):
        p = c
        best = abs(A[c, c])
        for r in range(c + 1, m):
            if abs(A[r, c]) > best:
                best = abs(A[r, c])
                p = r
        if not (best > 0.0) or not math.isfinite(best):
            return False
        if p != c:
            for j in range(m):
                A[c, j], A[p, j] = A[p, j], A[c, j]
                out[c, j], out[p, j] = out[p, j], out[c, j]
        piv = A[c, c]
        for j in range(m):
            A[c, j] /= piv
            out[c, j] /= piv
        for r in range(m):
            if r != c:
                f = A[r, c]
                if f != 0.0:
                    for j in range(m):
                        A[r, j] -= f * A[c, j]
                        out[r, j] -= f * out[c, j]
    return True


@njit
def _sandwich(A, P):
    """A P A' for 5x5 matrices, summed in a fixed order (as filterpy's dot products)."""
    AP = np.empty((N, N))
    for i in range(N):
        for j in range(N):
            acc = 0.0
            for k in range(N):
                acc += A[i, k] * P[k, j]
            AP[i, j] = acc
    out = np.empty((N, N))
    for i in range(N):
        for j in range(N):
            acc = 0.0
            for k in range(N):
                acc += AP[i, k] * A[j, k]
            out[i, j] = acc
    return out


@njit
def ekf_predict(x, P, dt, q):
    """Propagate x (5,) and P (5, 5) in place over dt > 0 s; q: process densities (5,).

    Returns False (x, P unchanged) if the result would not be finite.
    """
    th = x[2]
    v = x[3]
    w = x[4]
    th_mid = th + 0.5 * w * dt          # midpoint heading: exact for constant omega to 2nd order
    c = math.cos(th_mid)
    s = math.sin(th_mid)
    xn = np.empty(N)
    xn[0] = x[0] + v * c * dt
    xn[1] = x[1] + v * s * dt
    xn[2] = wrap(th + w * dt)
    xn[3] = v
    xn[4] = w
    F = _eye(np.empty((N, N)))
    F[0, 2] = -v * s * dt
    F[1, 2] = v * c * dt
    F[0, 3] = c * dt
    F[1, 3] = s * dt
    F[0, 4] = -0.5 * v * s * dt * dt
    F[1, 4] = 0.5 * v * c * dt * dt
    F[2, 4] = dt
    Pn = _sandwich(F, P)
    for i in range(N):
        Pn[i, i] += q[i] * dt
    if not _all_finite(xn, Pn):
        return False
    _store(x, P, xn, Pn)
    return True


@njit
def _gate_distance_sq(P, r2, y, mask):
    """Mahalanobis distance squared y' S^-1 y, S = P + R on the states in ``mask``."""
    idx = np.empty(N, np.int64)
    m = 0
    for k in range(N):
        if mask & (1 << k):
            idx[m] = k
            m += 1
    S = np.empty((m, m))
    for a in range(m):
        for b in range(m):
            S[a, b] = P[idx[a], idx[b]]
        S[a, a] += r2[idx[a]]
    SI = np.empty((m, m))
    if not _invert(S, m, SI):
        return math.nan
    d2 = 0.0
    for a in range(m):
        acc = 0.0
        for b in range(m):
            acc += SI[a, b] * y[idx[b]]
        d2 += y[idx[a]] * acc
    return d2


@njit
def ekf_update(x, P, r2, z, mask):
    """Stacked update with the measurements z[k] of state k for every bit k of mask.

    r2: measurement variances per state index (5,). Joseph-form covariance update.
    Returns False (x, P unchanged) if the result would not be finite.
    """
    idx = np.empty(N, np.int64)
    m = 0
    for k in range(N):
        if mask & (1 << k):
            idx[m] = k
            m += 1
    if m == 0:
        return True
    y = np.empty(m)
    for a in range(m):
        r = z[idx[a]] - x[idx[a]]
        if idx[a] == TH:
            r = wrap(r)
        y[a] = r
    S = np.empty((m, m))
    for a in range(m):
        for b in range(m):
            S[a, b] = P[idx[a], idx[b]]
        S[a, a] += r2[idx[a]]
    SI = np.empty((m, m))
    if not _invert(S, m, SI):
        return False
    # K = P H' S^-1  (N x m); P H' is the columns idx of P.
    K = np.empty((N, m))
    for i in range(N):
        for b in range(m):
            acc = 0.0
            for a in range(m):
                acc += P[i, idx[a]] * SI[a, b]
            K[i, b] = acc
    xn = np.empty(N)
    for i in range(N):
        acc = 0.0
        for a in range(m):
            acc += K[i, a] * y[a]
        xn[i] = x[i] + acc
    # I - K H: identity minus K scattered into the measured columns.
    A = _eye(np.empty((N, N)))
    for i in range(N):
        for a in range(m):
            A[i, idx[a]] -= K[i, a]
    Pn = _sandwich(A, P)
    for i in range(N):
        for j in range(N):
            krk = 0.0
            for a in range(m):
                krk += K[i, a] * r2[idx[a]] * K[j, a]
            Pn[i, j] += krk
    if not _all_finite(xn, Pn):
        return False
    xn[TH] = wrap(xn[TH])
    _store(x, P, xn, Pn)
    return True


@njit
def ekf_step(x, P, q, r2, dt, z0, z1, z2, z3, z4, mask, gate_on, gate_sq):
    """One reading: predict over dt (skipped if dt <= 0), gate GPS / magnetometer
    against the predicted state, fuse what is left in one stacked update.

    z0..z4: measurement of state k (used only if bit k of mask is set); gate_on:
    apply the innovation gate (y' S^-1 y <= gate_sq, S = H P H' + R) to the GPS
    pair (bits 0-1) and the magnetometer (bit 2). Returns the bits GPS_REJECTED,
    MAG_REJECTED, PREDICT_UNDONE, UPDATE_UNDONE.
    """
    flags = 0
    if dt > 0.0:
        if not ekf_predict(x, P, dt, q):
            flags |= PREDICT_UNDONE
    z = np.empty(N)
    z[0] = z0
    z[1] = z1
    z[2] = z2
    z[3] = z3
    z[4] = z4
    if gate_on:
        gps_mask = GPS_MASK + 0 * mask      # run-time ints: no literal-typed specialisations
        mag_mask = MAG_MASK + 0 * mask
        y = np.empty(N)
        for k in range(N):
            y[k] = z[k] - x[k]
        y[TH] = wrap(y[TH])
        if (mask & gps_mask) == gps_mask:
            # NaN (e.g. from an infinite residual) compares False: rejected.
            if not (_gate_distance_sq(P, r2, y, gps_mask) <= gate_sq):
                mask &= ~gps_mask
                flags |= GPS_REJECTED
        if mask & mag_mask:
            if not (_gate_distance_sq(P, r2, y, mag_mask) <= gate_sq):
                mask &= ~mag_mask
                flags |= MAG_REJECTED
    if mask != 0:
        if not ekf_update(x, P, r2, z, mask):
            flags |= UPDATE_UNDONE
    return flags
