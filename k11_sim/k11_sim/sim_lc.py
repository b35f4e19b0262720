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

Manual drive (issue 28): the controller's command goes through a command mux
(``k11_core.command_mux``, as ``twist_mux`` chooses) before the simulator's command
safety. Its inputs are the controller (priority 10, never too old) and
``/k11/manual_cmd`` (``geometry_msgs/Twist``, priority 100, 0.5 s of wall time: the
ground station's deadman keeps it fresh while the operator holds a key). With no
manual command ever received, the mux hands on the controller's own command object:
the records are unchanged bit for bit.

Each node stays its own executable (``sim_node``, ``lc_node``) for the rover
and for runs across processes.
"""
from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any, List, Optional

from geometry_msgs.msg import Twist

from k11_conversions import topics
from k11_conversions.node_main import run_nodes
from k11_core.command_mux import CommandMux, MuxInput, twist_to_wheel_speeds
from k11_core.rover import load_rover_parameters
from k11_core.sync import PublicationCounter
from k11_lc.lc_node import LcNode

from .sim_node import SimNode

if TYPE_CHECKING:
    import numpy as np

    from k11_core.types import SensorReading

CONTROLLER, MANUAL = 'k11_lc', 'manual'
MANUAL_TIMEOUT_S = 0.5


class MuxedController:
    """The in-process controller the simulator sees: ``lc``'s command through the mux.
    Everything else (``received``, ``INPUT_TOPICS``, ``refresh_outputs``,
    ``publisher_of``, ``input_listener``) is ``lc``'s own."""

    def __init__(self, lc: LcNode) -> None:
        self.__dict__['_lc'] = lc
        rover = load_rover_parameters(lc.get_parameter('rover_parameters_file').value)
        self.__dict__['_geometry'] = (rover.rover_width_m, rover.wheel_radius_m)
        self.__dict__['mux'] = CommandMux((MuxInput(CONTROLLER, 10),
                                           MuxInput(MANUAL, 100, MANUAL_TIMEOUT_S)))
        self.__dict__['_manual_seen'] = False
        self.__dict__['_last_selected'] = CONTROLLER
        lc.create_subscription(Twist, topics.MANUAL_CMD, self._on_manual, topics.COMMAND_QOS)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._lc, name)

    def __setattr__(self, name: str, value: Any) -> None:
        setattr(self._lc, name, value)   # input_listener, set by the simulator

    def _on_manual(self, msg: Twist) -> None:
        v, w = float(msg.linear.x), float(msg.angular.z)
        if not (math.isfinite(v) and math.isfinite(w)):
            self._lc.get_logger().warning(f'manual command refused: not finite ({v}, {w})',
                                          throttle_duration_sec=2.0)
            return
        track, radius = self._geometry
        self.mux.offer(MANUAL, twist_to_wheel_speeds(v, w, track, radius), time.monotonic())
        self.__dict__['_manual_seen'] = True

    def on_reading(self, reading: SensorReading) -> np.ndarray:
        command = self._lc.on_reading(reading)   # the controller runs every sample
        if not self._manual_seen:
            return command
        now = time.monotonic()
        self.mux.offer(CONTROLLER, command, now)
        name, chosen = self.mux.select(now)
        if name != self._last_selected:
            self.__dict__['_last_selected'] = name
            self._lc.get_logger().info(
                f'command mux: {name} in force at t={reading.stamp_s:.2f} s'
                + (' (manual drive)' if name == MANUAL else ' (manual drive handed back)'))
        return chosen


def main(args: Optional[List[str]] = None) -> None:
    counter = PublicationCounter()
    run_nodes([lambda: MuxedController(LcNode(in_process=True, counter=counter)),
               lambda lc: SimNode(controller=lc, counter=counter)], 'k11_sim', args)


if __name__ == '__main__':
    main()
