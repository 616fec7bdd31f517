"""QoS profiles of the graph (docs/GRAPH.md, "Topics and QoS").

Publishers of the lockstep topics offer RELIABLE + TRANSIENT_LOCAL (so the recorder's late
joins still receive the first steps); the nodes' subscriptions are VOLATILE so that any
reliable publisher matches them, a user's own node included.
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from heli_ft_control import topics

LOCKSTEP_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=topics.LOCKSTEP_DEPTH,
                          reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Subscriptions of the nodes: volatile, so any reliable publisher matches (a user's tool
# included); the publishers above offer transient-local for the recorder's late joins.
LOCKSTEP_SUB_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=topics.LOCKSTEP_DEPTH,
                              reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
# /clock: reliable and volatile. The publisher keeps LOCKSTEP_DEPTH samples so that a reliable
# reader that falls behind (the recorder on a loaded machine) can still be repaired; with a
# history of 1 it lost /clock messages. Subscriptions choose their own depth (rclpy's
# TimeSource: best effort, 1), so this changes nothing for them.
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=topics.LOCKSTEP_DEPTH,
                       reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
