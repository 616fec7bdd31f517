"""``observer`` node: the HOSMDO on /heli/state and /heli/actuator_cmd -> /heli/disturbance/estimate.

Step k needs state_k and the command u_{k-1} applied over the last interval (matched by
stamp); in real-time mode a missing u_{k-1} is replaced by the last command received.
Inputs are read raw and kept as unpacked tuples until their step is processed; the
estimate goes out as raw CDR (docs/GRAPH.md, "Speed of the graph").
"""
from __future__ import annotations

import sys

import numpy as np
from heli_msgs.msg import ActuatorCommand, DisturbanceEstimate, HeliState

from heli_ft_control import topics
from heli_ft_control.config import model_from, observer_config_from
from heli_ft_control.control.observer import DisturbanceObserver
from heli_ft_control.ros.common import INPUT_RANGE, HeliNode, StateInput, run_node
from heli_ft_control.ros.qos import LOCKSTEP_QOS, LOCKSTEP_SUB_QOS
from heli_ft_control.ros.conversions import (CdrEncoder, CdrReader, check_values, estimate_values_cdr,
                                             state_arrays_from_values)
from heli_ft_control.stamps import step_of_ns


class ObserverNode(StateInput, HeliNode):
    def __init__(self) -> None:
        super().__init__("observer")
        self.observer = DisturbanceObserver(model_from(self.values), observer_config_from(self.values))
        self.realtime = self.values["realtime"]
        self.states: dict[int, tuple] = {}
        self.cmds: dict[int, tuple] = {}
        self.last_cmd = (0.0, 0.0, 0.0, 0.0)
        self.next_k = 0
        self.pub = self.create_publisher(DisturbanceEstimate, topics.ESTIMATE, LOCKSTEP_QOS)
        self._dt_ns = self.dt_ns
        self._read_state = CdrReader("heli_msgs/msg/HeliState")
        self._read_cmd = CdrReader("heli_msgs/msg/ActuatorCommand")
        self._cdr = CdrEncoder("heli_msgs/msg/DisturbanceEstimate", "ned")
        # load the compiled kernel before the run, not at its first step: a throwaway observer
        z = np.zeros(3)
        DisturbanceObserver(model_from(self.values), observer_config_from(self.values)).update_values(
            z, z, z, np.zeros(4), self.dt)
        self.create_subscription(HeliState, topics.STATE, self.on_state, LOCKSTEP_SUB_QOS, raw=True)
        self.create_subscription(ActuatorCommand, topics.COMMAND, self.on_cmd, LOCKSTEP_SUB_QOS, raw=True)
        self.ready_when([self.pub], [topics.STATE])

    def on_cmd(self, raw: bytes) -> None:
        stamp, u = self._read_cmd.read(raw)
        k = step_of_ns(stamp, self._dt_ns)
        bad = check_values(u, INPUT_RANGE)
        if bad is not None:
            self.reject(f"actuator command of step {k}: {bad}")
        else:
            self.cmds[k] = u
            self.process()

    def process(self) -> None:
        while self.next_k in self.states:
            k = self.next_k
            if k > 0:
                if (k - 1) in self.cmds:
                    u_prev = self.cmds.pop(k - 1)
                elif self.realtime:
                    u_prev = self.last_cmd
                else:
                    return          # lockstep: wait for u_{k-1}
            else:
                u_prev = (0.0, 0.0, 0.0, 0.0)
            self.last_cmd = u_prev
            _, velocity, euler, omega = state_arrays_from_values(self.states.pop(k))
            est = self.observer.update_values(velocity, euler, omega, np.asarray(u_prev), self.dt)
            self.pub.publish(estimate_values_cdr(self._cdr, k * self._dt_ns, est, self.rejected))
            self.next_k += 1
            if self.cmds:
                for old in [j for j in self.cmds if j < k - 1]:
                    del self.cmds[old]


def main(args=None) -> int:
    return run_node(ObserverNode, "observer", args)


if __name__ == "__main__":
    sys.exit(main())
