"""Watching the loop in Foxglove: message schemas, the shipped layout, a protocol client.

Nothing here imports rclpy; the ``live_view`` node (:mod:`hysteresis_control.nodes.live_view`)
does the ROS side.
"""
