"""Thin rclpy adapters around the core classes: parameters in, messages to arrays, call, publish."""
