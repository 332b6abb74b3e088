"""hump_predictor: decision support for railway hump yards (ROS 2 Jazzy, rclpy)."""

__version__ = "0.1.0"
