"""heli_sim: the 6-DOF small-scale helicopter plant, wind and model uncertainty (numpy and numba; no ROS)."""
