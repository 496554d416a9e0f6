"""Plain algorithm modules of vamat_cell: no rclpy import, tested without ROS."""
