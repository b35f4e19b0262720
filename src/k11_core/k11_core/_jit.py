"""The compiled-kernel decorator shared by the rover and estimator kernels.

``njit``: numba's nopython compilation with an on-disk cache when numba is
importable; otherwise the same functions run as plain Python (slow, correct).

numba keys a function's cache on its own source file only, so a kernel whose
constants or callees live in another file (``rover.layout``, ``rover.kernels``)
would load a stale compilation after that file changed. The cache therefore lives
in a directory named by a digest of every source file of this package
(``__pycache__/numba-<digest>`` beside it, or under ``NUMBA_CACHE_DIR`` when that
is set): any change starts a fresh cache.
"""
import hashlib
import os
import shutil
import tempfile

_HERE = os.path.dirname(os.path.abspath(__file__))


def _source_digest() -> str:
    h = hashlib.sha1()
    for root, dirs, files in os.walk(_HERE):
        dirs[:] = sorted(d for d in dirs if d != '__pycache__')
        for name in sorted(files):
            if name.endswith('.py'):
                path = os.path.join(root, name)
                h.update(os.path.relpath(path, _HERE).encode())
                with open(path, 'rb') as fh:
                    h.update(fh.read())
    return h.hexdigest()[:16]


def _cache_dir() -> str:
    digest = _source_digest()
    user = os.environ.get('NUMBA_CACHE_DIR')
    parent = os.path.join(user, 'k11_core') if user else os.path.join(_HERE, '__pycache__')
    for base in (parent, os.path.join(tempfile.gettempdir(), f'k11_core-numba-{os.getuid()}')):
        path = os.path.join(base, f'numba-{digest}')
        try:
            os.makedirs(path, exist_ok=True)
        except OSError:
            continue
        if os.access(path, os.W_OK):
            # caches of earlier sources are dead weight; best effort
            for old in os.listdir(base):
                if old.startswith('numba-') and old != f'numba-{digest}':
                    shutil.rmtree(os.path.join(base, old), ignore_errors=True)
            return path
    return ''


try:  # pragma: no cover - exercised by whichever environment runs the tests
    import numba
    from numba.core import config as _numba_config

    _CACHE_DIR = _cache_dir()

    def njit(fn):
        if not _CACHE_DIR:
            return numba.njit(cache=False, nogil=True)(fn)
        # numba reads CACHE_DIR when the cache is created, i.e. here
        saved = _numba_config.CACHE_DIR
        _numba_config.CACHE_DIR = _CACHE_DIR
        try:
            return numba.njit(cache=True, nogil=True)(fn)
        finally:
            _numba_config.CACHE_DIR = saved

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    def njit(fn):
        return fn

    HAVE_NUMBA = False
