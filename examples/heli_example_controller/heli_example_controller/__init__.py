"""Example controller for the heli_ft_control testbed: a cascaded PD law as a ROS 2 node
(``pd_controller``) and as an in-process plugin (``heli_example_controller.plugin``)."""
