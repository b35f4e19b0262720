"""The compiled-kernel decorator shared by the rover and estimator kernels.

``njit``: numba's nopython compilation with an on-disk cache when numba is
importable; otherwise the same functions run as plain Python (slow, correct).
"""
try:  # pragma: no cover - exercised by whichever environment runs the tests
    import numba

    def njit(fn):
        return numba.njit(cache=True, nogil=True)(fn)

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    def njit(fn):
        return fn

    HAVE_NUMBA = False
