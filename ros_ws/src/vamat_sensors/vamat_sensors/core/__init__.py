"""Plain algorithm modules of vamat_sensors: no rclpy import, tested without ROS."""
