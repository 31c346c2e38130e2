"""Pure core: numpy/scipy/filterpy only, never rclpy."""
