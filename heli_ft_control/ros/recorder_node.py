"""``recorder`` node: every topic of the graph into ``<output_dir>/<run_id>/`` (rosbag2 MCAP).

Raw subscriptions: the CDR bytes are written exactly as they came off the wire, with the
message's simulated stamp as log time (so bag contents are deterministic). The run's
configuration is embedded as MCAP metadata. The bag is closed as soon as it holds the
plant's final status and, for a finished run, every message stamped t_0 .. t_N on every
lockstep topic (the recorder knows the count: N + 1 each); the node then stays up, like
``ros2 bag record``, until SIGINT. ``idle_timeout`` is only the safeguard for runs that
end otherwise (diverged, failed: the last step's messages may never come) or a lost
message: after the final status, close once no message came for that long. SIGINT/SIGTERM
close the bag too, which is how the launcher stops it when another node died.
"""
from __future__ import annotations

import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from heli_msgs.msg import RunStatus

from heli_ft_control import __version__, topics
from heli_ft_control.bag.write import BagWriter, qos_to_yaml
from heli_ft_control.stamps import header_stamp_ns
from heli_ft_control.errors import ConfigError
from heli_ft_control.bag.msgdefs import full_msgdef, type_hash
from heli_ft_control.ros.common import HeliNode, run_node
from heli_ft_control.ros.qos import LATCHED_QOS, LOCKSTEP_QOS

STEP_TOPICS = topics.PER_STEP

RECORDER_CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=topics.LOCKSTEP_DEPTH,
                                reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


def _type_class(ros_type: str):
    pkg, _, name = ros_type.split("/")
    module = __import__(f"{pkg}.msg", fromlist=[name])
    return getattr(module, name)


class RecorderNode(HeliNode):
    def __init__(self) -> None:
        super().__init__("recorder")
        v = self.values
        run_id = v["run_id"] or (f"{v['controller_mode'] or 'run'}-seed{v['seed']}-"
                                 f"{datetime.now(timezone.utc).strftime('%Y%m%dT%H%M%SZ')}")
        folder = Path(v["output_dir"]) / run_id
        if folder.exists():
            raise ConfigError(f"parameter 'run_id': {folder} exists already; refusing to overwrite a recording")
        self.writer = BagWriter(folder, chunk_size=v["chunk_size"])
        self.folder = folder
        self.final: RunStatus | None = None
        self.last_msg = time.monotonic()
        self.n_steps = int(round(v["duration"] / self.dt))
        self.step_counts = {t: 0 for t in STEP_TOPICS}
        self.complete = 0                 # STEP_TOPICS that hold all N + 1 steps
        self.closed_how = ""
        self._embed_config()
        self.subs = []
        for topic, ros_type in topics.RECORDED.items():
            qos = (RECORDER_CLOCK_QOS if topic == topics.CLOCK else LATCHED_QOS if topic in (topics.STATUS, topics.GUARD)
                   else LOCKSTEP_QOS)
            cls = _type_class(ros_type)
            self.subs.append(self.create_subscription(cls, topic, self._make_cb(topic, ros_type), qos, raw=True))
        self._ready_timer = self.wall_timer(0.05, self._check_ready)
        self._end_timer = self.wall_timer(0.1, self._check_end)
        self.get_logger().info(f"recording to {self.writer.path}")

    def _embed_config(self) -> None:
        v = self.values
        text = ""
        if v["config_file"]:
            try:
                text = Path(v["config_file"]).read_text()
            except OSError as exc:
                raise ConfigError(f"parameter 'config_file': cannot read {v['config_file']}: {exc}") from None
        meta = {"package": "heli_ft_control", "version": __version__, "git_commit": v["git_commit"] or "unknown",
                "controller_mode": v["controller_mode"], "label": v["controller_mode"] or self.folder.name,
                "seed": str(v["seed"]), "duration": repr(v["duration"]),
                "control_period": repr(v["control_period"]), "realtime": str(v["realtime"]).lower(),
                "config_file": v["config_file"], "config_yaml": text}
        self.writer.add_metadata("heli_ft_control", meta)
        self.writer.custom.update({k: meta[k] for k in ("controller_mode", "label", "seed", "git_commit", "version")})

    def _register(self, topic: str, ros_type: str) -> None:
        infos = self.get_publishers_info_by_topic(topic)
        self.writer.add_topic(topic, ros_type, full_msgdef(ros_type), qos_to_yaml([i.qos_profile for i in infos]),
                              type_hash(ros_type))

    def _make_cb(self, topic: str, ros_type: str):
        def cb(data: bytes) -> None:
            if self.writer.closed:
                return
            if topic not in self.writer.topics:
                self._register(topic, ros_type)
            self.writer.write(topic, data, header_stamp_ns(data))
            self.last_msg = time.monotonic()
            if topic in self.step_counts:
                self.step_counts[topic] += 1
                if self.step_counts[topic] == self.n_steps + 1:
                    self.complete += 1
            elif topic == topics.STATUS:
                self.on_status(deserialize_message(bytes(data), RunStatus))
            if self.final is not None:
                self._check_complete()
        return cb

    def _check_ready(self) -> None:
        # the guard and the diagnostics are optional for a controller (docs/CONTRACT.md)
        if all(self.count_publishers(t) >= 1 for t in topics.RECORDED if t not in topics.OPTIONAL):
            for topic, ros_type in topics.RECORDED.items():
                # diagnostics without a publisher yet are registered with their first message
                if topic != topics.DIAGNOSTICS or self.count_publishers(topic) >= 1:
                    self._register(topic, ros_type)
            self._ready_timer.cancel()
            self.announce_ready()

    def on_status(self, msg: RunStatus) -> None:
        """The final status (as recorded: the bag holds it before it is closed)."""
        if msg.state != RunStatus.RUNNING and self.final is None:
            self.final = msg

    def _check_complete(self) -> None:
        """Event-driven end: a finished run whose every step of every step topic is in the bag."""
        if (not self.writer.closed and self.final.state == RunStatus.FINISHED
                and self.complete == len(STEP_TOPICS)):
            self._close_after_run(f"all {self.n_steps + 1} steps of {len(STEP_TOPICS)} topics recorded")

    def _check_end(self) -> None:
        """Safeguard: after the final status, close once the graph has been quiet for idle_timeout."""
        if (self.final is not None and not self.writer.closed
                and time.monotonic() - self.last_msg > self.values["idle_timeout"]):
            short = {t: n for t, n in self.step_counts.items() if n != self.n_steps + 1}
            self._close_after_run(f"no message for {self.values['idle_timeout']:g} s"
                                  + (f"; steps recorded: {short}" if short and self.final.state == RunStatus.FINISHED
                                     else ""))

    def _close_after_run(self, why: str) -> None:
        self.close()
        self.closed_how = why
        self.get_logger().info(f"run ended ({self.final.reason or 'finished'}); bag closed ({why}): "
                               f"{self.writer.path}; waiting for SIGINT")

    def close(self) -> None:
        if not self.writer.closed:
            self.writer.close()

    def on_exit(self) -> None:
        self.close()


def main(args=None) -> int:
    return run_node(RecorderNode, "recorder", args)


if __name__ == "__main__":
    sys.exit(main())
