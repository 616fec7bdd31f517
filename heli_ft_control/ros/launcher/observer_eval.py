"""``replay --observer-eval``'s graph: one observer node, fed a bag's state and commands step by step.

:class:`ObserverEval` runs on the launcher's pieces (``Graph``: the node process and the
launcher's participant, stopped together, on a domain of its own); :func:`write_eval_bag`
writes the new bag, the recorded topics with the new estimates.
"""
from __future__ import annotations

import importlib
import time
from pathlib import Path

from heli_ft_control import topics
from heli_ft_control.bag.write import BagWriter
from heli_ft_control.ros.domain import graph_environment, lease_domain
from heli_ft_control.ros.launcher.graph import Graph, LauncherNode
from heli_ft_control.stamps import header_stamp_ns, step_of_cdr

READY_TIMEOUT = 30.0        # wall seconds the observer gets to report ready
STEP_TIMEOUT = 10.0         # wall seconds it gets for each estimate


def message_class(ros_type: str):
    """The generated message class of 'pkg/msg/Name'."""
    pkg, _, name = ros_type.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


class ObserverFeed(LauncherNode):
    """The launcher's participant of the re-evaluation: publishes the recorded state and
    commands to the observer node and collects its estimates by step."""

    def __init__(self, domain_id: int, info: dict, dt_ns: int) -> None:
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String

        from heli_ft_control.ros.qos import LATCHED_QOS, LOCKSTEP_QOS
        super().__init__(domain_id, "observer_eval", "replay")
        sub_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=topics.LOCKSTEP_DEPTH,
                             reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        self.estimates: dict[int, bytes] = {}
        self.ready: set[str] = set()
        self.node.create_subscription(message_class("heli_msgs/msg/DisturbanceEstimate"), topics.ESTIMATE,
                                      lambda raw: self.estimates.setdefault(step_of_cdr(raw, dt_ns), bytes(raw)),
                                      sub_qos, raw=True)
        self.node.create_subscription(String, topics.READY, lambda m: self.ready.add(m.data), LATCHED_QOS)
        self.state_pub = self.node.create_publisher(message_class(info[topics.STATE][0]), topics.STATE, LOCKSTEP_QOS)
        self.cmd_pub = self.node.create_publisher(message_class(info[topics.COMMAND][0]), topics.COMMAND,
                                                  LOCKSTEP_QOS)


class ObserverEval:
    """An observer node started with ``params`` on a domain of its own (its log in ``logs``),
    and the :class:`ObserverFeed` that feeds it; :meth:`stop` ends both and frees the domain."""

    def __init__(self, params: Path, info: dict, dt_ns: int, logs: Path) -> None:
        self.dt_ns = dt_ns
        self.lease = lease_domain()
        self.graph = Graph(logs, graph_environment(self.lease.domain_id))
        self.feeder: ObserverFeed | None = None
        try:
            self.proc = self.graph.nodes.start("observer", params)
            self.graph.participant = self.feeder = ObserverFeed(self.lease.domain_id, info, dt_ns)
        except BaseException:
            self.stop()
            raise

    @property
    def estimates(self) -> dict[int, bytes]:
        return self.feeder.estimates

    def wait_ready(self) -> str:
        """'' once the observer reported ready and subscribes state and commands, else why not."""
        f = self.feeder
        deadline = time.monotonic() + READY_TIMEOUT
        while "observer" not in f.ready or f.state_pub.get_subscription_count() < 1 or f.cmd_pub.get_subscription_count() < 1:
            f.spin(0.05)
            if self.proc.poll() is not None:
                return (f"the observer node exited ({self.proc.returncode}); see its log:\n"
                        + self.graph.nodes.log("observer").read_text()[-2000:])
            if time.monotonic() > deadline:
                return f"the observer node did not report ready within {READY_TIMEOUT:g} s"
        return ""

    def feed(self, states: list[tuple[int, bytes]], cmds: dict[int, bytes]) -> str:
        """Publish each recorded state (after the command of the step before) and wait for its
        estimate; '' once every estimate came, else which did not."""
        f = self.feeder
        for _, raw in states:
            k = step_of_cdr(raw, self.dt_ns)
            if k > 0 and (k - 1) in cmds:
                f.cmd_pub.publish(cmds[k - 1])
            f.state_pub.publish(raw)
            deadline = time.monotonic() + STEP_TIMEOUT
            while k not in f.estimates:
                f.spin(0.05)
                if time.monotonic() > deadline:
                    return f"no estimate for step {k} from the observer within {STEP_TIMEOUT:g} s"
        return ""

    def stop(self) -> list[str]:
        """Stop the observer process, then the feeder (Graph.stop), free the domain; what went wrong."""
        errors = self.graph.stop(timeout=10.0)
        self.lease.release()
        return errors


def write_eval_bag(folder: Path, src: Path, msgs, info: dict, estimates: dict[int, bytes], meta: dict) -> None:
    """The new bag in ``folder``: every recorded topic of ``msgs`` but the estimates, which are
    ``estimates``; ``meta`` as its heli_ft_control metadata."""
    writer = BagWriter(folder)
    for topic, (ros_type, msgdef) in info.items():
        writer.add_topic(topic, ros_type, msgdef)
    for topic, ts, raw, _ in msgs:
        if topic != topics.ESTIMATE:
            writer.write(topic, raw, ts)
    for k in sorted(estimates):
        writer.write(topics.ESTIMATE, estimates[k], header_stamp_ns(estimates[k]))
    writer.add_metadata("heli_ft_control", meta)
    writer.custom.update({"observer_eval_of": str(src)})
    writer.close()
