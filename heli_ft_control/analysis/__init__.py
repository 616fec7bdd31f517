"""Analysis layer: comparison tables, figures and studies computed from run data.

May import: the bag and sim layers, the control layer and the base modules; matplotlib,
scipy, pyarrow. Never rclpy and never a CLI module.
"""
