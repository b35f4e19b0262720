"""The core library imports no ROS: no rclpy, no message packages (design rule)."""
import ast
import pathlib

import k11_core

FORBIDDEN = ('rclpy', 'k11_msgs', 'k11_conversions', 'std_msgs', 'sensor_msgs', 'nav_msgs',
             'builtin_interfaces', 'rosgraph_msgs', 'diagnostic_msgs', 'rcl_interfaces')


def test_no_module_of_k11_core_imports_ros():
    offenders = []
    root = pathlib.Path(k11_core.__file__).parent
    modules = sorted(root.rglob('*.py'))
    assert len(modules) > 10
    for path in modules:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            offenders += [f'{path.relative_to(root)}: {n}' for n in names
                          if n.split('.')[0] in FORBIDDEN]
    assert not offenders, offenders
