"""Every package.xml declares what its code imports, and the interface package
depends on no package of ours (pure: parses files, starts nothing)."""
import ast
import os
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PACKAGES = {  # package folder -> its Python module folders (code, not tests)
    'src/k11_core': ['k11_core'],
    'k11_conversions': ['k11_conversions'],
    'k11_bags': ['k11_bags'],
    'k11_sim': ['k11_sim'],
    'k11_lc': ['k11_lc'],
    'k11_hw': ['k11_hw'],
    'k11_dx': ['k11_dx'],
    'k11_px': ['k11_px'],
    'k11_dm': ['k11_dm'],
    'k11_runner': ['k11_runner'],
    'k11_inprocess': ['k11_inprocess'],
    'k11_campaign': ['k11_campaign'],
    'k11_gs': ['k11_gs'],
}
OURS = {'k11_core', 'k11_msgs', 'k11_conversions', 'k11_bags', 'k11_sim', 'k11_lc', 'k11_hw',
        'k11_dx', 'k11_px', 'k11_dm', 'k11_runner', 'k11_bringup', 'k11_campaign',
        'k11_inprocess', 'k11_gs'}
ROS = {'rclpy', 'builtin_interfaces', 'std_msgs', 'sensor_msgs', 'nav_msgs', 'diagnostic_msgs',
       'rosgraph_msgs', 'rcl_interfaces', 'lifecycle_msgs', 'ament_index_python', 'std_srvs',
       'geometry_msgs'}
# Third-party import name -> the rosdep key a package.xml names it by.
THIRD_PARTY = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
               'numba': 'python3-numba', 'matplotlib': 'python3-matplotlib',
               'filterpy': 'python3-filterpy', 'can': 'python3-can',
               'cantools': 'python3-cantools', 'ortools': 'python3-ortools-pip',
               # rosbags and the codecs it brings (its own dependencies)
               'rosbags': 'python3-rosbags-pip', 'ruamel': 'python3-rosbags-pip',
               'lz4': 'python3-rosbags-pip', 'backports': 'python3-rosbags-pip',
               'compression': 'python3-rosbags-pip',
               'duckdb': 'python3-duckdb-pip', 'ray': 'python3-ray-pip',
               # the ground station's web stack (k11_gs)
               'fastapi': 'python3-fastapi-pip', 'uvicorn': 'python3-uvicorn-pip',
               'websockets': 'python3-websockets-pip'}


def declared(package_dir, kinds=('depend', 'exec_depend')):
    root = ET.parse(os.path.join(ROOT, package_dir, 'package.xml')).getroot()
    assert root.get('format') == '3', f'{package_dir}/package.xml is not format 3'
    return {e.text.strip() for kind in kinds for e in root.findall(kind)}


def imported(package_dir, modules):
    """Top-level names imported anywhere in the package's modules (absolute imports)."""
    names = {}
    for module in modules:
        for folder, _, files in os.walk(os.path.join(ROOT, package_dir, module)):
            for name in files:
                if not name.endswith('.py'):
                    continue
                path = os.path.join(folder, name)
                tree = ast.parse(open(path, encoding='utf-8').read(), path)
                for node in ast.walk(tree):
                    if isinstance(node, ast.Import):
                        tops = [a.name.split('.')[0] for a in node.names]
                    elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                        tops = [node.module.split('.')[0]]
                    else:
                        continue
                    for top in tops:
                        names.setdefault(top, os.path.relpath(path, ROOT))
    return names


@pytest.mark.parametrize('package_dir', sorted(PACKAGES))
def test_package_xml_declares_every_import(package_dir):
    deps = declared(package_dir)
    own = {os.path.basename(package_dir)}
    missing, unknown = [], []
    for top, where in sorted(imported(package_dir, PACKAGES[package_dir]).items()):
        if top in sys.stdlib_module_names or top in own:
            continue
        key = top if (top in OURS or top in ROS) else THIRD_PARTY.get(top)
        if key is None:
            unknown.append(f'{top} ({where})')
        elif key not in deps:
            missing.append(f'{key} (for "import {top}" in {where})')
    assert not unknown, (f'{package_dir}: imports with no known rosdep key: {unknown}; '
                         'add them to THIRD_PARTY')
    assert not missing, f'{package_dir}/package.xml lacks: {missing}'


@pytest.mark.parametrize('package_dir', sorted(set(PACKAGES) - {'k11_runner', 'k11_campaign',
                                                                'k11_inprocess'}))
def test_no_package_the_runner_starts_imports_the_runner(package_dir):
    # k11_runner starts the nodes (k11_runner -> k11_bringup -> their packages): a package
    # importing it back would need a dependency cycle, which colcon refuses. Tools
    # (tools/paper.py) read run folders with k11_runner.folder; packages use k11_core.records.
    # k11_campaign and k11_inprocess are above the runner (they start runs through it, or
    # step one for it; the runner finds the engine at run time; nothing starts them).
    where = imported(package_dir, PACKAGES[package_dir]).get('k11_runner')
    assert where is None, f'{where} imports k11_runner'


def test_the_interface_package_depends_on_no_package_of_ours():
    deps = declared('k11_msgs', ('depend', 'exec_depend', 'build_depend', 'buildtool_depend'))
    assert not deps & OURS, f'k11_msgs depends on {sorted(deps & OURS)}'
    cmake = open(os.path.join(ROOT, 'k11_msgs', 'CMakeLists.txt'), encoding='utf-8').read()
    assert 'ament_python_install_package' not in cmake, 'k11_msgs installs Python of its own'


def test_every_package_is_built_by_the_setup():
    setup = open(os.path.join(ROOT, 'scripts', 'setup.sh'), encoding='utf-8').read()
    for package_dir in list(PACKAGES) + ['k11_msgs']:
        name = os.path.basename(package_dir)
        assert package_dir in setup or name in setup, f'scripts/setup.sh does not build {name}'
