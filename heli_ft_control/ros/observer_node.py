"""``observer`` node: the HOSMDO on /heli/state and /heli/actuator_cmd -> /heli/disturbance/estimate.

Step k needs state_k and the command u_{k-1} applied over the last interval (matched by
stamp); in real-time mode a missing u_{k-1} is replaced by the last command received.
"""
from __future__ import annotations

import sys

import numpy as np
from heli_msgs.msg import ActuatorCommand, DisturbanceEstimate, HeliState

from heli_ft_control import topics
from heli_ft_control.config import model_from, observer_config_from
from heli_ft_control.control.observer import DisturbanceObserver
from heli_ft_control.ros.common import HeliNode, raw_decoder, run_node
from heli_ft_control.ros.qos import LOCKSTEP_QOS, LOCKSTEP_SUB_QOS
from heli_ft_control.ros.conversions import command_from_dict, estimate_to_msg, state_from_dict, state_values


class ObserverNode(HeliNode):
    def __init__(self) -> None:
        super().__init__("observer")
        self.observer = DisturbanceObserver(model_from(self.values), observer_config_from(self.values))
        self.realtime = self.values["realtime"]
        self.states: dict[int, dict] = {}
        self.cmds: dict[int, tuple] = {}
        self.last_cmd = (0.0, 0.0, 0.0, 0.0)
        self.next_k = 0
        self.pub = self.create_publisher(DisturbanceEstimate, topics.ESTIMATE, LOCKSTEP_QOS)
        self.decode_state = raw_decoder("heli_msgs/msg/HeliState")
        self.decode_cmd = raw_decoder("heli_msgs/msg/ActuatorCommand")
        self.create_subscription(HeliState, topics.STATE, self.on_state, LOCKSTEP_SUB_QOS, raw=True)
        self.create_subscription(ActuatorCommand, topics.COMMAND, self.on_cmd, LOCKSTEP_SUB_QOS, raw=True)
        self.ready_when([self.pub], [topics.STATE])

    def on_state(self, raw: bytes) -> None:
        k, d = self.decode_checked(self.decode_state, raw, state_values, "state")
        if k is not None and k >= self.next_k and k not in self.states:
            self.states[k] = state_from_dict(d)
            self.process()

    def on_cmd(self, raw: bytes) -> None:
        k, d = self.decode_checked(self.decode_cmd, raw, command_from_dict, "actuator command")
        if k is not None:
            self.cmds[k] = command_from_dict(d)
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
            s = self.states.pop(k)
            est = self.observer.update_arrays(s["velocity"], s["euler"], s["angular_velocity"], np.asarray(u_prev),
                                              self.dt)
            msg = DisturbanceEstimate()
            self.stamp_of(k, msg.header.stamp)
            estimate_to_msg(msg, est)
            msg.rejected_inputs = self.rejected
            self.pub.publish(msg)
            self.next_k += 1
            for old in [j for j in self.cmds if j < k - 1]:
                del self.cmds[old]


def main(args=None) -> int:
    return run_node(ObserverNode, "observer", args)


if __name__ == "__main__":
    sys.exit(main())
