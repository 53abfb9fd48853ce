"""The ROS 2 nodes: thin shells that translate messages and call the cores."""
