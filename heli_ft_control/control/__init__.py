"""Control layer: the reference, the HOSMDO observer and the control laws (docs/MODEL.md).

May import: numpy, numba, ``heli_sim`` and ``heli_ft_control.errors``. Never rclpy, bag
I/O, plotting or anything above it. The ROS nodes, ``simulate``, campaigns and studies
all call these same classes.
"""
