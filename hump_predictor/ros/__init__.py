"""Everything that imports rclpy: the node, its QoS profiles and message classes, the tools
that talk DDS (synthetic stream, live replay, recorder), the demo and its client."""
