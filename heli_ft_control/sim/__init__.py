"""In-process simulation: the closed loop of one run, batch campaigns over seeds, and the one
local executor (``pool``) that campaigns and studies share.

May import: ``heli_sim``, ``heli_ft_control.control`` and the base modules
(``config``, ``records``, ``metrics``, ``errors``, ``topics``). Never rclpy, bags or plots.
"""
