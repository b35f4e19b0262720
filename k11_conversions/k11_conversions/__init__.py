"""ROS-side glue shared by the K11 nodes (installed by the k11_msgs package).

* ``topics``: every topic and service name of the graph with its QoS profile
  (the topic map of k11_msgs/README.md in code).
* ``convert``: k11_core plain types <-> k11_msgs messages.

This is node-side code: it may import rclpy and message types. Algorithms do
not belong here; they live in k11_core.
"""
