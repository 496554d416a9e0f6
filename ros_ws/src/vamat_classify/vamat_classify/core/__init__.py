"""Plain algorithm modules of vamat_classify: no rclpy import, tested without ROS."""
