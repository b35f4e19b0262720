"""Processes the runner adds to a graph from its options (ROS-free): the oracle diagnoser
(``oracle_delay_s``) and the rosbag2 recorder (``record``)."""
from __future__ import annotations

import os
from typing import List, Optional, Sequence, Tuple

from .graph import Graph, ProcessSpec

ORACLE = 'k11_dx_oracle'           # the process and sync participant of the oracle
BAG_RECORDER = 'k11_bag_recorder'  # the process and sync participant of the bag recorder


def oracle_process(delay_s: float, name: str = ORACLE) -> ProcessSpec:
    """``k11_dx oracle_node``: the simulator's true faults as a perfect diagnosis
    (IDENTIFIED, diagnoser 'oracle') ``delay_s`` after each onset."""
    return ProcessSpec(label=name, kind='node', package='k11_dx', executable='oracle_node',
                       node_name=name, parameters=(('use_sim_time', True),
                                                   ('delay_s', float(delay_s))))


def recorder_process(bag_dir: str, topics: Sequence[str] = (), storage: str = 'mcap',
                     compression: str = 'zstd', sync: bool = True,
                     custom_data: Optional[dict] = None,
                     name: str = BAG_RECORDER) -> ProcessSpec:
    """The bag recorder as a process of a graph: ``k11_bags bag_record`` writing
    ``bag_dir`` (must not exist) on simulated time; ``topics`` empty = the topic map.
    With ``sync`` it is a sync participant named ``name``: add ``name`` to the
    simulator's ``sync_participants`` (see :func:`with_recorder`)."""
    params: List[Tuple[str, object]] = [
        ('output', os.path.abspath(bag_dir)), ('storage', storage),
        ('compression', compression), ('sync', bool(sync)), ('use_sim_time', True)]
    if topics:
        params.append(('topics', ','.join(topics)))
    if custom_data:
        params.append(('custom_data', ','.join(f'{k}={v}' for k, v in custom_data.items())))
    return ProcessSpec(label=name, kind='node', package='k11_bags',
                       executable='bag_record', node_name=name, parameters=tuple(params))


def gs_process(port: int, url_file: str, sensor_stream: bool = False,
               name: str = 'k11_gs') -> ProcessSpec:
    """The ground station (``k11_gs gs_node``) on 127.0.0.1:``port``, writing its URL to
    ``url_file``; ``sensor_stream``: it also reads every sample of /k11/sensors (for a
    run paced near real time)."""
    return ProcessSpec(label=name, kind='node', package='k11_gs', executable='gs_node',
                       node_name=name, parameters=(('port', int(port)),
                                                   ('url_file', os.path.abspath(url_file)),
                                                   ('sensor_stream', bool(sensor_stream))))


def with_process(graph: Graph, spec: ProcessSpec) -> Graph:
    """A new graph with ``spec`` appended."""
    return Graph(path=graph.path, args=dict(graph.args), processes=graph.processes + (spec,))


def with_recorder(graph: Graph, participants: Sequence[str], bag_dir: str,
                  **options: object) -> Tuple[Graph, List[str]]:
    """``graph`` with the bag recorder appended and ``participants`` with its name (when
    synced). The simulator reads ``sync_participants`` when the graph file is loaded:
    load it again with the returned list before starting it."""
    spec = recorder_process(bag_dir, **options)
    names = list(participants)
    if options.get('sync', True) and spec.label not in names:
        names.append(spec.label)
    return with_process(graph, spec), names
