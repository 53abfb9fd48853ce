"""Line-of-sight guidance, depth and speed profiles (pure)."""
