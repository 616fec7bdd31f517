"""``reference`` node: publishes /heli/reference for every lockstep step.

The reference is a function of time only, so it runs ahead of the plant: on /heli/state of
step k it makes sure the references up to step k + AHEAD are out (each once). The
controller then finds ref_k waiting when state_k arrives, which keeps the reference off
the lockstep's critical path. AHEAD stays well inside the subscribers' queue depth. The
state is read raw (only its stamp is needed).
"""
from __future__ import annotations

import sys

from heli_msgs.msg import HeliState, TrajectoryReference

from heli_ft_control import topics
from heli_ft_control.config import reference_config_from
from heli_ft_control.control.reference import Reference
from heli_ft_control.stamps import step_of_cdr
from heli_ft_control.ros.common import HeliNode, run_node
from heli_ft_control.ros.qos import LOCKSTEP_QOS, LOCKSTEP_SUB_QOS
from heli_ft_control.ros.conversions import reference_to_msg

AHEAD = 200


class ReferenceNode(HeliNode):
    def __init__(self) -> None:
        super().__init__("reference")
        self.reference = Reference(reference_config_from(self.values))
        self.n_steps = int(round(self.values["duration"] / self.dt))
        self.next_k = 0
        self.pub = self.create_publisher(TrajectoryReference, topics.REFERENCE, LOCKSTEP_QOS)
        self.create_subscription(HeliState, topics.STATE, self.on_state, LOCKSTEP_SUB_QOS, raw=True)
        self.ready_when([self.pub], [topics.STATE])

    def publish_upto(self, k: int) -> None:
        while self.next_k <= min(k, self.n_steps):
            msg = TrajectoryReference()
            self.stamp_of(self.next_k, msg.header.stamp)
            reference_to_msg(msg, self.reference.sample(self.next_k * self.dt))
            self.pub.publish(msg)
            self.next_k += 1

    def on_state(self, raw: bytes) -> None:
        k = step_of_cdr(raw, self.dt_ns)
        if k < 0 or k > self.n_steps:
            self.reject(f"state stamped outside the run (step {k})")
            return
        if k + 1 >= self.next_k:
            self.publish_upto(k + AHEAD)


def main(args=None) -> int:
    return run_node(ReferenceNode, "reference", args)


if __name__ == "__main__":
    sys.exit(main())
