"""``observer`` node: the HOSMDO on /heli/state and /heli/actuator_cmd -> /heli/disturbance/estimate.

The estimate of step k integrates the observer over [t_{k-1}, t_k] with the model at
state_{k-1} and the command u_{k-1} applied over that interval (matched by stamp): it
needs nothing of state_k. In lockstep the node therefore publishes estimate_k as soon as
u_{k-1} is in (estimate_0 on state_0), while the plant integrates the same interval,
taking state_{k-1} in in the same call; the observer is off the lockstep's critical path, and every
estimate is the one the in-process simulation computes (docs/GRAPH.md, "Speed of the
graph"). In real-time mode estimate_k waits for state_k, and a missing u_{k-1} is replaced
by the last command received. In lockstep, inputs are checked in place and kept raw, and
the measurement, the prediction and the estimate's encoding are one compiled call
(wire/kernels.py; docs/GRAPH.md, "Speed of the graph"); in real-time mode they are
unpacked as tuples. The estimate goes out as raw CDR. The node is the ROS side; the two
kinds of step are :class:`LockstepSteps` (which inputs an estimate needs: ros/lockstep.py
``ObserverInputs``) and :class:`RealtimeSteps`.
"""
from __future__ import annotations

import sys

import numpy as np
from heli_msgs.msg import ActuatorCommand, DisturbanceEstimate, HeliState

from heli_ft_control import topics
from heli_ft_control.config import model_from, observer_config_from
from heli_ft_control.control.observer import DisturbanceObserver
from heli_ft_control.ros.lockstep import ObserverInputs
from heli_ft_control.ros.node import INPUT_RANGE, HeliNode, run_node
from heli_ft_control.ros.qos import LOCKSTEP_QOS, LOCKSTEP_SUB_QOS
from heli_ft_control.stamps import step_of_ns
from heli_ft_control.wire import wires as ck
from heli_ft_control.wire.codec import (
    STATE_CHECKED,
    CdrEncoder,
    CdrReader,
    check_values,
    estimate_values_cdr,
    state_arrays_from_values,
)


class ObserverNode(HeliNode):
    def __init__(self) -> None:
        super().__init__("observer")
        self.observer = DisturbanceObserver(model_from(self.values), observer_config_from(self.values))
        self.n_steps = int(round(self.values["duration"] / self.dt))
        self.pub = self.create_publisher(DisturbanceEstimate, topics.ESTIMATE, LOCKSTEP_QOS)
        self.steps = RealtimeSteps(self) if self.values["realtime"] else LockstepSteps(self)
        self.on_state, self.on_cmd = self.steps.on_state, self.steps.on_cmd     # the raw-input callbacks
        self.create_subscription(HeliState, topics.STATE, self.on_state, LOCKSTEP_SUB_QOS, raw=True)
        self.create_subscription(ActuatorCommand, topics.COMMAND, self.on_cmd, LOCKSTEP_SUB_QOS, raw=True)
        self.ready_when([self.pub], [topics.STATE])

    def fresh_observer(self) -> DisturbanceObserver:
        """A throwaway observer of the same configuration (to load the compiled kernels before the run)."""
        return DisturbanceObserver(model_from(self.values), observer_config_from(self.values))


class LockstepSteps:
    """Lockstep: one compiled call per message (wire/kernels.py; docs/GRAPH.md, "The critical
    path"). Inputs are checked in place and kept raw; the measurement and the prediction decode
    them, and the prediction writes the estimate, which goes out as it is."""

    def __init__(self, node: ObserverNode) -> None:
        self.node = node
        self.inputs = ObserverInputs(node.n_steps)
        self.wire = ck.ObserverWire(node.observer, node.dt, node.dt_ns, INPUT_RANGE)
        self.wire.warm(node.fresh_observer())

    def on_state(self, raw: bytes) -> None:
        k, raw = self.wire.inputs.accept(raw, ck.STATE_IN, "state", self.node.reject)
        if k is not None and self.inputs.keep_state(k, raw):
            self.process()

    def on_cmd(self, raw: bytes) -> None:
        k, raw = self.wire.inputs.accept(raw, ck.COMMAND_IN, "actuator command", self.node.reject)
        if k is not None:
            self.inputs.keep_command(k, raw)
            self.process()

    def process(self) -> None:
        node = self.node
        while (got := self.inputs.take()) is not None:
            k, state, cmd = got
            if k == 0:                      # estimate_0: the first measurement's (zero)
                self.wire.measure(state)
                node.pub.publish(self.wire.estimate(0, node.rejected))
            else:                           # state_{k-1} taken in and the prediction, in one call
                node.pub.publish(self.wire.update(ck.EMPTY if state is None else state, cmd, k, node.rejected))


class RealtimeSteps:
    """Real-time mode: estimate_k waits for state_k; a missing u_{k-1} is replaced by the last
    command received. Inputs are unpacked as tuples."""

    def __init__(self, node: ObserverNode) -> None:
        self.node = node
        self.states: dict[int, tuple] = {}
        self.cmds: dict[int, tuple] = {}
        self.last_cmd = (0.0, 0.0, 0.0, 0.0)
        self.next_k = 0
        self._read_state = CdrReader("heli_msgs/msg/HeliState")
        self._read_cmd = CdrReader("heli_msgs/msg/ActuatorCommand")
        self._cdr = CdrEncoder("heli_msgs/msg/DisturbanceEstimate", "ned")
        z = np.zeros(3)                     # load the compiled kernels before the run
        node.fresh_observer().update_values(z, z, z, np.zeros(4), node.dt)

    def on_state(self, raw: bytes) -> None:
        got = self.node.read_input(self._read_state, raw, "state")
        if got is None:
            return
        vals = got[1]
        k = vals[0]
        bad = check_values(vals[STATE_CHECKED], INPUT_RANGE)
        if bad is not None:
            self.node.reject(f"state of step {k}: {bad}")
        elif k >= self.next_k and k not in self.states:
            self.states[k] = vals
            self.process()

    def on_cmd(self, raw: bytes) -> None:
        got = self.node.read_input(self._read_cmd, raw, "actuator command")
        if got is None:
            return
        stamp, u = got
        k = step_of_ns(stamp, self.node.dt_ns)
        bad = check_values(u, INPUT_RANGE)
        if bad is not None:
            self.node.reject(f"actuator command of step {k}: {bad}")
        else:
            self.cmds[k] = u
            self.process()

    def process(self) -> None:
        node = self.node
        while self.next_k in self.states:
            k = self.next_k
            u_prev = self.cmds.pop(k - 1, self.last_cmd) if k > 0 else (0.0, 0.0, 0.0, 0.0)
            self.last_cmd = u_prev
            _, velocity, euler, omega = state_arrays_from_values(self.states.pop(k))
            est = node.observer.update_values(velocity, euler, omega, np.asarray(u_prev), node.dt)
            node.pub.publish(estimate_values_cdr(self._cdr, k * node.dt_ns, est, node.rejected))
            self.next_k = k + 1
            if self.cmds:
                for old in [j for j in self.cmds if j < k - 1]:
                    del self.cmds[old]


def main(args=None) -> int:
    return run_node(ObserverNode, "observer", args)


if __name__ == "__main__":
    sys.exit(main())
