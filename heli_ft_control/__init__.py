"""heli_ft_control: finite-time helicopter trajectory tracking with a HOSMDO, as a ROS 2 SIL testbed.

Core math (numpy only) lives in modules that never import rclpy; the ROS node adapters
live in ``heli_ft_control.ros``; docs/ARCHITECTURE.md maps the layers.
"""

__version__ = "0.1.0"
