"""The hump-tower dashboard: the yard's live state in a browser page, without ROS.

:mod:`~hump_predictor.dashboard.state` builds the page's model from core values,
:mod:`~hump_predictor.dashboard.layout` the yard drawing, :mod:`~hump_predictor.dashboard.server`
serves the page and pushes every change over a WebSocket, :mod:`~hump_predictor.dashboard.player`
plays a recorded day.  The rclpy side is :mod:`hump_predictor.ros.dashboard`.
"""
