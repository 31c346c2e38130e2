"""Pure core: numpy/shapely/scipy only, never rclpy."""
