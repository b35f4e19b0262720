"""k11_sim sim_lc: the simulator and the locomotion controller in one process.

Two nodes, each with its own name (``k11_sim``, ``k11_lc``), parameters and
topics, on one events executor. The simulator hands each sensor sample to the
controller and takes the command back directly, as rclcpp's intra-process
delivery does, so the 20 Hz loop costs no middleware round trip; both still
publish their topics for everyone else (only while someone subscribes), and
the rest of the graph joins through the sync point (time_mode ``blocks``).

Parameters go to each node by name, e.g.
``--ros-args --params-file k11_sim/config/sim.yaml --params-file k11_lc/config/lc.yaml``
or ``-p k11_sim:seed:=3 -p k11_lc:controller:=proportional`` (a bare ``-p name:=v``
would reach both nodes and be refused by the one that lacks it).

Each node stays its own executable (``sim_node``, ``lc_node``) for the rover
and for runs across processes.
"""
from __future__ import annotations

from typing import List, Optional

from k11_conversions.node_main import run_nodes
from k11_core.sync import PublicationCounter
from k11_lc.lc_node import LcNode

from .sim_node import SimNode


def main(args: Optional[List[str]] = None) -> None:
    counter = PublicationCounter()
    run_nodes([lambda: LcNode(in_process=True, counter=counter),
               lambda lc: SimNode(controller=lc, counter=counter)], 'k11_sim', args)


if __name__ == '__main__':
    main()
