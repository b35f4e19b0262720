"""The numba cache directory is named by a digest of the package's sources, so a kernel
never loads a compilation made against another version of a file it depends on
(numba itself checks only the function's own file)."""
import os

from k11_core import _jit


def test_the_digest_follows_the_kernels_and_what_they_import(tmp_path, monkeypatch):
    pkg = tmp_path / 'pkg'
    (pkg / 'rover').mkdir(parents=True)
    (pkg / 'rover' / 'layout.py').write_text('E_IPL = 64\n')
    (pkg / 'rover' / 'cell.py').write_text(
        'from . import layout as LY\n\n\n@K.njit\ndef f():\n    return LY.E_IPL\n')
    (pkg / 'follower.py').write_text('x = 1\n')          # no kernel, not imported by one
    monkeypatch.setattr(_jit, '_HERE', str(pkg))
    sources = {os.path.relpath(p, pkg) for p in _jit._kernel_sources()}
    assert {os.path.join('rover', 'cell.py'), os.path.join('rover', 'layout.py')} <= sources
    assert 'follower.py' not in sources
    before = _jit._source_digest()
    (pkg / 'rover' / 'layout.py').write_text('E_IPL = 65\n')     # a dependency changes
    after = _jit._source_digest()
    assert after != before
    (pkg / 'follower.py').write_text('x = 2\n')                  # an unrelated module
    assert _jit._source_digest() == after


def test_a_new_digest_gets_a_fresh_directory_and_the_old_one_goes(tmp_path, monkeypatch):
    pkg = tmp_path / 'pkg'
    pkg.mkdir()
    (pkg / 'a.py').write_text('@njit\ndef f():\n    return 1\n')
    monkeypatch.setattr(_jit, '_HERE', str(pkg))
    monkeypatch.setenv('NUMBA_CACHE_DIR', str(tmp_path / 'cache'))
    first = _jit._cache_dir()
    assert os.path.isdir(first) and os.path.basename(first).startswith('numba-')
    assert first.startswith(str(tmp_path / 'cache' / 'k11_core'))
    (pkg / 'a.py').write_text('@njit\ndef f():\n    return 2\n')
    second = _jit._cache_dir()
    assert second != first and os.path.isdir(second)
    assert not os.path.exists(first)


def test_the_package_kernels_use_the_digest_directory():
    assert _jit.HAVE_NUMBA, 'numba is a requirement (requirements/)'
    assert os.path.basename(_jit._CACHE_DIR) == f'numba-{_jit._source_digest()}'
