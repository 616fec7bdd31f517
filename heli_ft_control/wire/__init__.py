"""Wire layer: the heli_msgs message layouts and their CDR bytes, in one place.

- ``msgdefs``: the message definitions (from the installed heli_msgs, else the source tree);
- ``cdr``: a definition's fields (``layout_plan``), and the general CDR decoder (bags, tools);
- ``layout``: the one layout walk (``field_offsets``) and what is computed from it: each
  field's value positions and the input specs of the compiled checks;
- ``codec``: :class:`CdrEncoder` / :class:`CdrReader` (the exact bytes rclpy produces) and
  the input checks every node applies;
- ``kernels``: the compiled per-message checks and per-step calls of the built-in nodes,
  and the layouts they assume (checked against the computed ones);
- ``wires``: the nodes' side of those calls: buffers, outgoing messages and their encode
  plans, the input specs and checks, ``PlantWire``, ``ControllerWire``, ``ObserverWire``.

May import: numpy, numba, rosbags and the layers below (control, heli_sim, base modules).
Never rclpy or the generated message classes: bags and the in-process tools use it too.
"""
