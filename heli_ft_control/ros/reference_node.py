"""``reference`` node: publishes /heli/reference for every lockstep step.

The reference is a function of time only, so it runs a little ahead of the plant: on
/heli/state of step k it makes sure the references up to step k + AHEAD are out (each
once). The controller then finds ref_{k+1} waiting when state_{k+1} arrives, which keeps
the reference off the lockstep's critical path, one message per step and no bursts (a
burst of look-ahead messages steals a core from the critical path of the graph; docs/GRAPH.md,
"Speed of the graph"). The state is read raw (only its stamp is needed); references go
out as raw CDR.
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
from heli_ft_control.ros.conversions import CdrEncoder, reference_cdr

AHEAD = 2


class ReferenceNode(HeliNode):
    def __init__(self) -> None:
        super().__init__("reference")
        self.reference = Reference(reference_config_from(self.values))
        self.n_steps = int(round(self.values["duration"] / self.dt))
        self.next_k = 0
        self._dt_ns = self.dt_ns
        self._cdr = CdrEncoder("heli_msgs/msg/TrajectoryReference", "ned")
        reference_cdr(self._cdr, 0, self.reference.sample(0.0))     # load the kernel before the run
        self.pub = self.create_publisher(TrajectoryReference, topics.REFERENCE, LOCKSTEP_QOS)
        self.create_subscription(HeliState, topics.STATE, self.on_state, LOCKSTEP_SUB_QOS, raw=True)
        self.ready_when([self.pub], [topics.STATE])

    def publish_upto(self, k: int) -> None:
        last = min(k, self.n_steps)
        while self.next_k <= last:
            j = self.next_k
            self.pub.publish(reference_cdr(self._cdr, j * self._dt_ns, self.reference.sample(j * self.dt)))
            self.next_k = j + 1

    def on_state(self, raw: bytes) -> None:
        k = step_of_cdr(raw, self._dt_ns)
        if k < 0 or k > self.n_steps:
            self.reject(f"state stamped outside the run (step {k})")
            return
        self.publish_upto(k + AHEAD)


def main(args=None) -> int:
    return run_node(ReferenceNode, "reference", args)


if __name__ == "__main__":
    sys.exit(main())
