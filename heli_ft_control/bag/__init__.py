"""Bag layer: rosbag2-compatible MCAP reading, writing and recovery, CDR decoding and
message definitions.

May import: mcap, rosbags, numpy and the base modules (``records``, ``errors``,
``topics``). Never rclpy (bags are read and written without ROS), never the analysis or
CLI layers.
"""
