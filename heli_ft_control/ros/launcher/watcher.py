"""The launcher's status watcher: a peer of the start-up handshake that follows /heli/status."""
from __future__ import annotations

from heli_ft_control.ros.launcher.graph import LauncherNode

# the name the launcher's status watcher reports on /heli/ready (run_graph adds it to the plant's wait_for)
WATCHER = "sil"


class StatusWatcher(LauncherNode):
    """A tiny rclpy node on the graph's domain that follows /heli/status.

    It is a peer of the start-up handshake (``WATCHER`` in the plant's ``wait_for``): once it
    has matched the plant's /heli/status publisher it reports ready on /heli/ready, so the
    launcher sees the run from its first status to its last the moment they are published.
    Without it, a watcher that discovered the plant late would get the final status only at
    Fast DDS's next periodic announcement, and every graph would wait that long
    (docs/GRAPH.md, "Discovery at start-up")."""

    def __init__(self, domain_id: int) -> None:
        from heli_msgs.msg import RunStatus
        from std_msgs.msg import String

        from heli_ft_control import topics
        from heli_ft_control.ros.qos import LATCHED_QOS
        super().__init__(domain_id, "sil_status", "sil: status watcher")
        self.status = None
        self._status_topic = topics.STATUS
        self.node.create_subscription(RunStatus, topics.STATUS, self._cb, LATCHED_QOS)
        self._ready = String(data=WATCHER)
        self._ready_pub = self.node.create_publisher(String, topics.READY, LATCHED_QOS)
        self._announced = False

    def _cb(self, msg) -> None:
        self.status = msg

    def spin(self, timeout: float) -> None:
        if not self._announced and self._plant_status_matched():
            self._ready_pub.publish(self._ready)
            self._announced = True
        super().spin(timeout)

    def _plant_status_matched(self) -> bool:
        """A /heli/status publisher of another node is known (not the ExternalGuard's, which is ours)."""
        own = self.node.get_name()
        return any(i.node_name != own for i in self.node.get_publishers_info_by_topic(self._status_topic))
