"""Authenticated yard messages (EN 50159, category 3): canonical encoding, keys, checks.

Plain Python without ROS: it works on rclpy's messages and on rosbags' alike.  See the
README's "Security" section for the scheme and the key rotation procedure.
"""
