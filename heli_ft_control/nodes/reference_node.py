"""``reference`` node: publishes /heli/reference for every lockstep step.

On /heli/state of step k it publishes the reference of steps k and k + 1 (each once), so the
controller finds ref_{k+1} waiting when state_{k+1} arrives: the reference is a function of
time only, and this keeps it off the lockstep's critical path.
"""
from __future__ import annotations

import sys

from heli_msgs.msg import HeliState, TrajectoryReference

from .. import topics
from ..config import reference_config_from
from ..reference import Reference
from .common import LOCKSTEP_QOS, LOCKSTEP_SUB_QOS, HeliNode, finite, run_node
from .conversions import reference_to_msg, state_values


class ReferenceNode(HeliNode):
    def __init__(self) -> None:
        super().__init__("reference")
        self.reference = Reference(reference_config_from(self.values))
        self.n_steps = int(round(self.values["duration"] / self.dt))
        self.next_k = 0
        self.pub = self.create_publisher(TrajectoryReference, topics.REFERENCE, LOCKSTEP_QOS)
        self.create_subscription(HeliState, topics.STATE, self.on_state, LOCKSTEP_SUB_QOS)
        self._ready_timer = self.wall_timer(0.05, self._check_ready)

    def _check_ready(self) -> None:
        if self.pub.get_subscription_count() >= 1 and self.count_publishers(topics.STATE) >= 1:
            self._ready_timer.cancel()
            self.announce_ready()

    def publish_upto(self, k: int) -> None:
        while self.next_k <= min(k, self.n_steps):
            msg = TrajectoryReference()
            self.stamp_of(self.next_k, msg.header.stamp)
            reference_to_msg(msg, self.reference.sample(self.next_k * self.dt))
            self.pub.publish(msg)
            self.next_k += 1

    def on_state(self, msg: HeliState) -> None:
        if not finite(state_values(msg)):
            self.reject(f"state of step {msg.step}: not finite")
            return
        self.publish_upto(int(msg.step) + 1)


def main(args=None) -> int:
    return run_node(ReferenceNode, "reference", args)


if __name__ == "__main__":
    sys.exit(main())
