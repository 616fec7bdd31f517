"""In-process simulation: the closed loop of one run and batch campaigns over seeds.

May import: ``heli_sim``, ``heli_ft_control.control`` and the base modules
(``config``, ``records``, ``metrics``, ``errors``, ``topics``). Never rclpy, bags or plots.
"""
