"""rosbag2-compatible MCAP writer (no ROS needed): one run folder = one .mcap + metadata.yaml.

MCAP profile ``ros2``, schemas ``ros2msg`` with full dependency text, messages ``cdr`` as
they came off the wire, channel metadata ``offered_qos_profiles``, rosbag2's
``metadata.yaml`` beside the file, and the run's provenance as MCAP metadata. Chunks go to
disk as they fill (``flush`` after each), so a run that is cut short loses at most the
chunk being filled; ``close`` writes the summary and metadata.yaml.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.writer import CompressionType, Writer

from heli_ft_control import __version__


@dataclass
class _Topic:
    channel_id: int
    ros_type: str
    qos_yaml: str
    type_hash: str
    count: int = 0


class BagWriter:
    def __init__(self, folder: str | Path, chunk_size: int = 262144, compression: str = "zstd") -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=False)
        self.file_name = f"{self.folder.name}_0.mcap"
        self.path = self.folder / self.file_name
        self._f = open(self.path, "wb")
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[compression]
        self._w = Writer(self._f, chunk_size=chunk_size, compression=comp)
        self._w.start(profile="ros2", library=f"heli_ft_control {__version__}")
        self._schemas: dict[str, int] = {}
        self.topics: dict[str, _Topic] = {}
        self.custom: dict[str, str] = {}
        self.t_min: int | None = None
        self.t_max: int | None = None
        self.closed = False
        self._unflushed = 0

    def add_topic(self, topic: str, ros_type: str, msgdef: str, qos_yaml: str = "", type_hash: str = "") -> None:
        if topic in self.topics:
            return
        if ros_type not in self._schemas:
            self._schemas[ros_type] = self._w.register_schema(name=ros_type, encoding="ros2msg",
                                                              data=msgdef.encode())
        cid = self._w.register_channel(topic=topic, message_encoding="cdr", schema_id=self._schemas[ros_type],
                                       metadata={"offered_qos_profiles": qos_yaml, "topic_type_hash": type_hash})
        self.topics[topic] = _Topic(cid, ros_type, qos_yaml, type_hash)

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        t = self.topics[topic]
        self._w.add_message(channel_id=t.channel_id, log_time=log_time_ns, data=bytes(data),
                            publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
                            sequence=t.count)
        t.count += 1
        self.t_min = log_time_ns if self.t_min is None else min(self.t_min, log_time_ns)
        self.t_max = log_time_ns if self.t_max is None else max(self.t_max, log_time_ns)
        self._unflushed += len(data)
        if self._unflushed > 65536:
            self.flush()

    def flush(self) -> None:
        self._f.flush()
        self._unflushed = 0

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self._w.add_metadata(name, {k: str(v) for k, v in data.items()})

    def metadata_yaml(self) -> dict:
        t0 = self.t_min or 0
        dur = (self.t_max or 0) - t0
        total = sum(t.count for t in self.topics.values())
        return {"rosbag2_bagfile_information": {
            "version": 8,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": dur},
            "starting_time": {"nanoseconds_since_epoch": t0},
            "message_count": total,
            "topics_with_message_count": [
                {"topic_metadata": {"name": name, "type": t.ros_type, "serialization_format": "cdr",
                                    "offered_qos_profiles": t.qos_yaml, "type_description_hash": t.type_hash},
                 "message_count": t.count}
                for name, t in self.topics.items()],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.file_name],
            "files": [{"path": self.file_name, "starting_time": {"nanoseconds_since_epoch": t0},
                       "duration": {"nanoseconds": dur}, "message_count": total}],
            "custom_data": dict(self.custom),
            "ros_distro": "jazzy",
        }}

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        meta = self.metadata_yaml()
        self._w.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(meta, sort_keys=False)})
        self._w.finish()
        self._f.flush()
        os.fsync(self._f.fileno())
        self._f.close()
        # metadata.yaml appears atomically and last: its presence means the bag is complete
        tmp = self.folder / ".metadata.yaml.tmp"
        with open(tmp, "w", encoding="utf-8") as f:
            yaml.safe_dump(meta, f, sort_keys=False)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.folder / "metadata.yaml")


def qos_to_yaml(profiles) -> str:
    """rosbag2's offered_qos_profiles text for a list of rclpy QoSProfile-like objects."""
    out = []
    for q in profiles:
        def dur(d):
            ns = d.nanoseconds if hasattr(d, "nanoseconds") else 0
            if ns <= 0 or ns >= 2**63 - 1:
                return {"sec": 9223372036, "nsec": 854775807}
            return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}
        out.append({"history": int(q.history), "depth": int(q.depth), "reliability": int(q.reliability),
                    "durability": int(q.durability), "deadline": dur(q.deadline), "lifespan": dur(q.lifespan),
                    "liveliness": int(q.liveliness), "liveliness_lease_duration": dur(q.liveliness_lease_duration),
                    "avoid_ros_namespace_conventions": bool(q.avoid_ros_namespace_conventions)})
    return yaml.safe_dump(out, sort_keys=False)
