"""ROS layer: the thin rclpy node adapters, QoS, domain leases, exit guards and the graph
runner that ``sil``, ``replay`` and observer re-evaluation share.

May import: rclpy and the message packages, the control, sim and bag layers and the base
modules. Never the analysis or CLI layers. Nodes move data in and out and call the
control classes; there is no control math here.
"""
