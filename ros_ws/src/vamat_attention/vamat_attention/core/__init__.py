"""Plain algorithm modules of vamat_attention: no rclpy import, tested without ROS."""
