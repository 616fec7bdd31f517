"""ROS layer: the thin rclpy node adapters and the launcher.

- ``node``: the node base (parameters from the schema, input checks, the bounded main);
- ``nodes/``: the executables (plant, reference, observer, controller, recorder, bridge);
- ``launcher/``: the run plan, processes, shared memory, the status watcher, external nodes, ``run_graph``, batches;
- ``qos``, ``domain`` (domain leases), ``shutdown`` (the bounded exit), ``inbox``.

May import: rclpy and the message packages, and every layer below (sim, bag, wire, live,
control, base modules). Never the analysis or CLI layers. Nodes move data in and out and
call the control classes; there is no control math here.
"""
