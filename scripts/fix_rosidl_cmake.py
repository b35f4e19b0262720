"""Repair the ROS 2 Jazzy PyPI wheels' CMake exports (a known defect).

Each ``share/*/cmake/*rosidl_generator_pyExport.cmake`` of the wheels names the
include dirs of the machine that built them (``/opt/python/cp311-cp311/...``).
CMake then refuses to configure any interface package that depends on them.
This rewrites them to this venv's Python and numpy include dirs. Idempotent.

    python scripts/fix_rosidl_cmake.py VENV
"""
import pathlib
import re
import sys
import sysconfig

import numpy

PYTHON_INCLUDE = re.compile(r'/opt/python/cp3\d+-cp3\d+/include/python3\.\d+')
NUMPY_INCLUDE = re.compile(
    r'/opt/python/cp3\d+-cp3\d+/lib/python3\.\d+/site-packages/numpy/(_core|core)/include')


def main(venv: str) -> int:
    py_inc = sysconfig.get_paths()['include']
    np_inc = numpy.get_include()
    fixed = 0
    for path in pathlib.Path(venv, 'share').glob('*/cmake/*rosidl_generator_pyExport.cmake'):
        text = path.read_text()
        new = NUMPY_INCLUDE.sub(np_inc, PYTHON_INCLUDE.sub(py_inc, text))
        if new != text:
            path.write_text(new)
            fixed += 1
    left = [str(p) for p in pathlib.Path(venv, 'share').glob('*/cmake/*.cmake')
            if '/opt/python/' in p.read_text()]
    print(f'[setup] rosidl exports repaired: {fixed} files (python {py_inc}, numpy {np_inc})',
          file=sys.stderr)
    if left:
        print('[setup] still pointing at /opt/python: ' + ', '.join(left), file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1]))
