"""A separate process that publishes invalid messages into a running graph (fault tests).

python injector.py SECONDS: every 20 ms, a NaN actuator command and an Inf state, both
stamped far beyond the run so they can only be rejected, never used.
"""
from __future__ import annotations

import math
import sys
import time

import rclpy
from heli_msgs.msg import ActuatorCommand, HeliState
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)  # a plain tool's QoS


def main() -> int:
    rclpy.init()
    node = rclpy.create_node("fault_injector")
    cmd_pub = node.create_publisher(ActuatorCommand, "/heli/actuator_cmd", QOS)
    state_pub = node.create_publisher(HeliState, "/heli/state", QOS)
    end = time.monotonic() + float(sys.argv[1])
    n = 0
    while time.monotonic() < end:
        cmd = ActuatorCommand()
        cmd.header.stamp.sec = 100000
        cmd.collective = math.nan
        cmd_pub.publish(cmd)
        st = HeliState()
        st.header.stamp.sec = 100000
        st.step = 20_000_000
        st.position = [math.inf, 0.0, 0.0]
        state_pub.publish(st)
        n += 1
        rclpy.spin_once(node, timeout_sec=0.02)
    print(n, flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
