"""A separate process that listens to a replay: python replay_listener.py N_EXPECTED TOPIC [TOPIC ...]

Prints one JSON line {topic: [stamps ns...], "/clock": count} once every topic has N
messages (or after 60 s).
"""
from __future__ import annotations

import json
import sys
import time

import rclpy
from heli_msgs.msg import ActuatorCommand, HeliState
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

TYPES = {"state": HeliState, "cmd": ActuatorCommand}


def main() -> int:
    n = int(sys.argv[1])
    wanted = sys.argv[2:]
    rclpy.init()
    node = rclpy.create_node("replay_listener")
    qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
    got = {t: [] for t in wanted}
    clock = [0]
    for spec in wanted:
        kind = "state" if "state" in spec else "cmd"
        node.create_subscription(TYPES[kind], spec, lambda m, s=spec: got[s].append(
            m.header.stamp.sec * 10**9 + m.header.stamp.nanosec), qos)
    node.create_subscription(Clock, "/clock", lambda m: clock.__setitem__(0, clock[0] + 1),
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT))
    end = time.monotonic() + 60
    while time.monotonic() < end and any(len(v) < n for v in got.values()):
        rclpy.spin_once(node, timeout_sec=0.05)
    for _ in range(10):
        rclpy.spin_once(node, timeout_sec=0.02)
    print(json.dumps({**got, "/clock": clock[0]}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
