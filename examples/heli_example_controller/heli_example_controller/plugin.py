"""The same cascaded PD law as an in-process controller plugin of heli_ft_control.

Protocol (heli_ft_control.control.plugins.ControllerPlugin): a class with a no-argument
constructor, the attributes ``name`` and ``uses_estimate``, and

    reset(model, params, dt)                     once before a run
    compute(t, state, reference, estimate) -> [col, lon, lat, ped]   once per step

``model`` has the nominal model's attributes (g, Z_w, Z_col, tau, L_b, ... as in
heli_sim.model.HeliModel), ``state`` has position, velocity, euler, omega, ``reference``
has pos (rows P_d and its 4 derivatives), yaw, yaw_rate, yaw_accel. Nothing of the testbed
is imported here: the class is duck-typed against that protocol.

    simulate --controller heli_example_controller.plugin:CascadedPDPlugin
    controller --ros-args --params-file FILE -p plugin:=heli_example_controller.plugin:CascadedPDPlugin
"""
from __future__ import annotations

from heli_example_controller.law import MODEL_DEFAULTS, CascadedPD, Gains


class CascadedPDPlugin:
    name = "example_pd"
    uses_estimate = False        # the law does not read the disturbance estimate

    def __init__(self) -> None:
        self.law = CascadedPD()

    def reset(self, model, params=None, dt=None) -> None:
        values = {k: float(getattr(model, k)) for k in MODEL_DEFAULTS if hasattr(model, k)}
        self.law = CascadedPD(values, Gains())

    def compute(self, t, state, reference, estimate=None):
        omega = getattr(state, "omega", None)
        if omega is None:
            omega = getattr(state, "angular_velocity")
        p = reference.pos
        return self.law.command(state.position, state.velocity, state.euler, omega, p[0], p[1], p[2],
                                float(reference.yaw), float(reference.yaw_rate), float(reference.yaw_accel))
