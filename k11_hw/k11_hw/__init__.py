"""K11 hardware bridge (paper 3.1-3.3): CAN protocol, ROS-free bridge core, virtual K11.

Modules:
    protocol     the K11 DBC (dbc/k11.dbc) and its mapping onto SensorReading
    phone        the phone's UDP datagram format
    bridge       BridgeCore: CAN + phone -> SensorReading, wheel commands -> CAN (behind
                 k11_core.command_safety: watchdog, speed and acceleration limits)
    virtual_k11  the k11_core Simulator speaking the protocol
    recording    candump/ASC record and replay
    bridge_node  the ROS 2 lifecycle node (the only module importing rclpy)
"""
