"""The walker graph: one thin rclpy node per file."""
