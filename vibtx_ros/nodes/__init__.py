"""ROS 2 nodes: thin rclpy wiring around the ROS-free core. Only this package imports rclpy."""
