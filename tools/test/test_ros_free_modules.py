"""Only node modules import ROS (docs/ARCHITECTURE.md, the placement rule), in every package.

Every module of every Python package of ours is read (an AST walk: imports at module
level, in classes and inside functions, and ``importlib.import_module`` / ``__import__``
of a constant name). A module that is not listed in NODE_MODULES below must import
neither ROS (rclpy and the rest of the client library, any message, service or interface
package, the rosidl runtime) nor one of the listed node modules (which would bring ROS in
with it). Pure: parses files, imports nothing, starts nothing.
"""
import ast
import os

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PACKAGES = {  # package folder -> its Python module folder (code, not tests)
    'src/k11_core': 'k11_core',
    'k11_conversions': 'k11_conversions',
    'k11_bags': 'k11_bags',
    'k11_sim': 'k11_sim',
    'k11_lc': 'k11_lc',
    'k11_hw': 'k11_hw',
    'k11_dx': 'k11_dx',
    'k11_px': 'k11_px',
    'k11_dm': 'k11_dm',
    'k11_runner': 'k11_runner',
    'k11_campaign': 'k11_campaign',
    'k11_inprocess': 'k11_inprocess',
    'k11_gs': 'k11_gs',
}

ANYWHERE, IN_FUNCTIONS = 'anywhere', 'only inside functions'
# module -> (where it may import ROS, why it may)
NODE_MODULES = {
    'k11_sim.sim_node': (ANYWHERE, 'the simulator node'),
    'k11_sim.sim_lc': (ANYWHERE, 'the simulator + controller process (one node)'),
    'k11_lc.lc_node': (ANYWHERE, 'the locomotion controller node'),
    'k11_hw.bridge_node': (ANYWHERE, 'the lifecycle node over the ROS-free BridgeCore'),
    'k11_dx.dx_node': (ANYWHERE, 'the diagnoser nodes (qed_node, mmae_node)'),
    'k11_dx.oracle_node': (ANYWHERE, 'the oracle diagnoser node'),
    'k11_px.px_node': (ANYWHERE, 'the prognoser node'),
    'k11_dm.dm_node': (ANYWHERE, 'the decision maker node'),
    'k11_bags.record_node': (ANYWHERE, 'the bag recorder node (bag_record)'),
    'k11_bags.replay_node': (ANYWHERE, 'the bag replay node (bag_replay)'),
    'k11_runner.recorder_node': (ANYWHERE, "the runner's recorder node"),
    'k11_runner.standin_node': (ANYWHERE, 'the stand-in DX / PX / DM nodes'),
    'k11_gs.gs_node': (ANYWHERE, 'the ground station node (its web app is ROS-free)'),
    # The run library: importable without ROS (RunSpec, RunFolder, the graph); run() and
    # domain_is_busy() start rclpy when called.
    'k11_runner.runner': (IN_FUNCTIONS, 'run() joins the graph as the recorder node'),
    # The in-process engine calls no rclpy: it imports the node modules (inside functions)
    # for their parameter tables and core factories.
    'k11_inprocess.engine': (IN_FUNCTIONS, "the nodes' parameter tables and core factories"),
    # k11_conversions is the node glue (docs/ARCHITECTURE.md): messages, QoS, parameters.
    'k11_conversions.convert': (ANYWHERE, 'glue: core types <-> messages'),
    'k11_conversions.fault_service': (ANYWHERE, 'glue: the InjectFault request'),
    'k11_conversions.mirrors': (ANYWHERE, 'glue: the standard-message mirrors'),
    'k11_conversions.node_main': (ANYWHERE, 'glue: the main() idiom and the executor'),
    'k11_conversions.params': (ANYWHERE, 'glue: parameter tables and descriptors'),
    'k11_conversions.plans': (ANYWHERE, 'glue: plans <-> messages'),
    'k11_conversions.records': (ANYWHERE, 'glue: run records <-> messages'),
    'k11_conversions.sync': (ANYWHERE, 'glue: the sync participant'),
    'k11_conversions.topics': (ANYWHERE, 'glue: topic names and QoS profiles'),
}

# Top-level import names that are ROS, by name or by ending.
ROS_NAMES = {'rclpy', 'rosbag2_py', 'launch_ros', 'message_filters', 'tf2_ros',
             'builtin_interfaces', 'rosgraph_msgs'}
ROS_PREFIXES = ('rcl', 'rmw', 'rosidl')
ROS_SUFFIXES = ('_msgs', '_srvs', '_interfaces')
# Not ROS in this sense (no client library, no middleware, no message types):
NOT_ROS = {
    'ament_index_python',   # a plain-Python reader of the installed share/ index files
    'rosbags',              # a pure-Python bag reader and writer (no ROS installation)
}


def is_ros(name):
    top = name.split('.')[0]
    if top in NOT_ROS:
        return False
    return (top in ROS_NAMES or top.startswith(ROS_PREFIXES) or top.endswith(ROS_SUFFIXES))


def modules():
    """(module name, path) of every module of every package."""
    out = []
    for folder, code in PACKAGES.items():
        base = os.path.join(ROOT, folder)
        for dirpath, dirnames, filenames in os.walk(os.path.join(base, code)):
            dirnames[:] = sorted(d for d in dirnames if d != '__pycache__')
            for f in sorted(filenames):
                if f.endswith('.py'):
                    path = os.path.join(dirpath, f)
                    parts = os.path.relpath(path, base)[:-3].split(os.sep)
                    if parts[-1] == '__init__':
                        parts = parts[:-1]
                    out.append(('.'.join(parts), path))
    return out


def imports(module, path):
    """(line, imported module name, inside a function) of every import in the file."""
    is_package = path.endswith('__init__.py')
    package = module if is_package else module.rpartition('.')[0]
    found = []

    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                      ast.Lambda))
            names = []
            if isinstance(child, ast.Import):
                names = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    parts = package.split('.')
                    parts = parts[:len(parts) - (child.level - 1)]
                    base = '.'.join(parts + ([child.module] if child.module else []))
                else:
                    base = child.module
                # 'from pkg import mod' may import a module: name both.
                names = [base] + [f'{base}.{a.name}' for a in child.names if a.name != '*']
            elif (isinstance(child, ast.Call) and child.args
                  and isinstance(child.args[0], ast.Constant)
                  and isinstance(child.args[0].value, str)
                  and (getattr(child.func, 'attr', None) == 'import_module'
                       or getattr(child.func, 'id', None) in ('__import__', 'import_module'))):
                names = [child.args[0].value]
            found.extend((child.lineno, n, in_function) for n in names)
            visit(child, inner)

    visit(ast.parse(open(path, encoding='utf-8').read(), path), False)
    return found


def violations():
    brings_ros = {m for m, (where, _) in NODE_MODULES.items() if where == ANYWHERE}
    found = []
    for module, path in modules():
        where = NODE_MODULES.get(module, (None, ''))[0]
        if where == ANYWHERE:
            continue
        for line, name, in_function in imports(module, path):
            if where == IN_FUNCTIONS and in_function:
                continue
            if is_ros(name) or name in brings_ros:
                found.append(f'{os.path.relpath(path, ROOT)}:{line}: {name}'
                             + (' (at module level)' if where == IN_FUNCTIONS else ''))
    return found


def test_only_node_modules_import_ros():
    found = violations()
    assert not found, ('non-node modules that import ROS (move the ROS part into the node '
                       'module, or list a node module in NODE_MODULES with the reason):\n'
                       + '\n'.join(found))


def test_every_listed_node_module_exists_and_every_package_was_read():
    names = {m for m, _ in modules()}
    assert set(NODE_MODULES) <= names, sorted(set(NODE_MODULES) - names)
    for code in PACKAGES.values():
        assert code in names, code
    assert len(names) > 100


def test_the_walk_sees_imports_inside_functions_and_relative_ones(tmp_path):
    path = tmp_path / 'mod.py'
    path.write_text('import numpy\n'
                    'from . import dx_node\n'
                    'def f():\n'
                    '    import rclpy\n'
                    '    importlib.import_module("std_msgs.msg")\n')
    got = imports('k11_dx.mod', str(path))
    assert (2, 'k11_dx.dx_node', False) in got
    assert (4, 'rclpy', True) in got and (5, 'std_msgs.msg', True) in got
    assert is_ros('rclpy.node') and is_ros('k11_msgs.msg') and is_ros('rcl_interfaces.msg')
    assert is_ros('builtin_interfaces.msg') and is_ros('std_srvs.srv')
    assert not is_ros('ament_index_python.packages') and not is_ros('numpy')
