"""``replay BAG``: republish a bag's topics with their recorded timing, /clock from bag time.

replay BAG [--rate R] [--loop] [--start-offset S] [--topics T ...] [--remap FROM:=TO ...]
           [--no-clock] [--wait-for-subscribers] [--delay S] [--foxglove [PORT]] [--foxglove-host HOST]
replay BAG --observer-eval [--params-file F] [--out DIR]

Like ``ros2 bag play``: messages go out as the recorded CDR bytes, paced by their log times
divided by ``--rate``; /clock is published from bag time (the recorded /clock is not
replayed twice), so ``use_sim_time`` nodes follow the bag. ``--foxglove`` also streams the
played messages to Foxglove like ``sil --foxglove`` (docs/GRAPH.md, "Live view").

``--observer-eval`` feeds the recorded /heli/state and /heli/actuator_cmd, step by step, into
a fresh ``observer`` node (the bag's own parameters, or ``--params-file``), records its
estimates with the recorded state, commands, reference and truth into a new bag, and
reports how the new estimates differ from the recorded ones.
"""
from __future__ import annotations

import argparse
import math
import re
import sys
import tempfile
import time
from pathlib import Path

from heli_ft_control import topics
from heli_ft_control.errors import BagError, ConfigError
from heli_ft_control.ros.shutdown import finish, teardown
from heli_ft_control.stamps import period_ns, step_of_cdr


def read_raw(path: Path, wanted: set[str] | None = None):
    """[(topic, log_time_ns, raw, ros_type)] in log-time order, and {topic: (type, msgdef)}."""
    from rosbags.highlevel import AnyReader

    from heli_ft_control.bag.recover import is_unclosed
    if is_unclosed(path):
        return read_raw_unclosed(path, wanted)
    out, info = [], {}
    try:
        with AnyReader([path]) as reader:
            conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
            for c in conns:
                info[c.topic] = (c.msgtype, c.msgdef.data)
            for con, ts, raw in reader.messages(connections=conns):
                out.append((con.topic, ts, bytes(raw), con.msgtype))
    except Exception as exc:  # noqa: BLE001
        raise BagError(f"{path}: cannot read the bag: {type(exc).__name__}: {exc}") from None
    return out, info


def read_raw_unclosed(path: Path, wanted: set[str] | None = None):
    """read_raw of a bag that was never closed: its complete records, with a warning."""
    from heli_ft_control.bag.recover import describe, scan_bag
    s = scan_bag(path)
    info, topic_of = {}, {}
    for cid, ch in s.channels.items():
        sch = s.schemas.get(ch.schema_id)
        if sch is not None and (wanted is None or ch.topic in wanted):
            info[ch.topic] = (sch.name, sch.data.decode())
            topic_of[cid] = ch.topic
    out = sorted(((topic_of[m.channel_id], m.log_time, bytes(m.data), info[topic_of[m.channel_id]][0])
                  for m in s.messages if m.channel_id in topic_of), key=lambda m: m[1])
    print(f"replay: warning: {describe(path, s)}", file=sys.stderr, flush=True)
    return out, info


TOPIC_RE = re.compile(r"^/?[A-Za-z_~{][A-Za-z0-9_{}~]*(/[A-Za-z_][A-Za-z0-9_]*)*$")


def parse_remaps(items: list[str]) -> dict[str, str]:
    """--remap FROM:=TO items as {from: to}; BagError naming one that is not a valid ROS topic name."""
    out = {}
    for item in items:
        if ":=" not in item:
            raise BagError(f"--remap expects FROM:=TO, got {item!r}")
        a, b = item.split(":=", 1)
        for name in (a, b):
            if not TOPIC_RE.match(name) or "__" in name or name.endswith("/"):
                raise BagError(f"--remap {item!r}: {name!r} is not a valid ROS topic name "
                               "(letters, digits, '_' and '/'; no '__', not starting with a digit)")
        out[a] = b
    return out


def play(args) -> int:
    import rclpy
    from rclpy.duration import Duration

    path = Path(args.bag)
    msgs, info, start_ns = messages_to_play(args, path)
    publish_clock = not args.no_clock
    remap = parse_remaps(args.remap)
    stream = live_stream(args, info)
    rclpy.init()
    node = rclpy.create_node("replay")
    code = 1
    try:
        pubs, clock_pub = publishers(node, info, remap, publish_clock)
        if args.wait_for_subscribers:
            deadline = time.monotonic() + 30.0
            while any(p.get_subscription_count() == 0 for p in pubs.values()) and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.05)
        end = time.monotonic() + args.delay
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.02)
        sent = 0
        while True:
            sent += send(msgs, pubs, clock_pub, stream, start_ns, args.rate)
            if not args.loop:
                break
        for p in pubs.values():
            p.wait_for_all_acked(Duration(seconds=5.0))
        print(f"replay: {sent} messages from {path} on {len(pubs)} topic(s)"
              + (" with /clock" if clock_pub else ""), flush=True)
        code = 0
        return code
    except KeyboardInterrupt:
        code = 130
        return code
    finally:
        if stream is not None:
            stream.close()
        teardown("replay", code, node=node)


def messages_to_play(args, path: Path):
    """The bag's messages from --start-offset on (the recorded /clock left out when replay
    publishes its own), its topics, and the log time replay starts at; BagError if none."""
    wanted = set(args.topics) if args.topics else None
    msgs, info = read_raw(path, wanted)
    if wanted:
        missing = wanted - set(info)
        if missing:
            raise BagError(f"{path}: no topic(s) {', '.join(sorted(missing))} in the bag "
                           f"(it has {', '.join(sorted(read_raw(path, None)[1])) or 'no topics'})")
    if not args.no_clock:               # replay publishes /clock itself, from bag time
        msgs = [m for m in msgs if m[0] != topics.CLOCK]
    if not msgs:
        raise BagError(f"{path}: nothing to replay")
    t_first = msgs[0][1]
    start_ns = t_first + int(args.start_offset * 1e9)
    msgs = [m for m in msgs if m[1] >= start_ns]
    if not msgs:
        raise BagError(f"--start-offset {args.start_offset:g} s is past the bag's last message "
                       f"({(max(m[1] for m in read_raw(path, wanted)[0]) - t_first) / 1e9:.3f} s after its first)")
    return msgs, info, start_ns


def publishers(node, info: dict, remap: dict[str, str], publish_clock: bool):
    """A publisher per recorded topic (its QoS as in the graph; under its --remap name), and
    the /clock publisher (None with --no-clock)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from heli_ft_control.ros.launcher.observer_eval import message_class
    from heli_ft_control.ros.qos import CLOCK_QOS, LATCHED_QOS, LOCKSTEP_QOS
    pubs = {}
    for topic, (ros_type, _) in info.items():
        if publish_clock and topic == topics.CLOCK:
            continue
        qos = (LOCKSTEP_QOS if topic in topics.RECORDED and topic not in (topics.CLOCK, topics.STATUS)
               else LATCHED_QOS if topic == topics.STATUS
               else QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.VOLATILE))
        try:
            pubs[topic] = node.create_publisher(message_class(ros_type), remap.get(topic, topic), qos)
        except (ImportError, AttributeError):
            node.get_logger().warning(f"type {ros_type} of {topic} is not installed; not replayed")
    clock_pub = node.create_publisher(Clock, remap.get(topics.CLOCK, topics.CLOCK), CLOCK_QOS) if publish_clock else None
    return pubs, clock_pub


def send(msgs, pubs: dict, clock_pub, stream, start_ns: int, rate: float) -> int:
    """Publish the messages once at their recorded times over ``rate``, /clock before each new
    log time; the number sent."""
    from rosgraph_msgs.msg import Clock
    wall0 = time.monotonic()
    last_clock = None
    sent = 0
    for topic, ts, raw, _ in msgs:
        if topic not in pubs:
            continue
        due = wall0 + (ts - start_ns) / 1e9 / rate
        while True:
            now = time.monotonic()
            if now >= due:
                break
            time.sleep(min(due - now, 0.01))
        if clock_pub is not None and ts != last_clock:
            c = Clock()
            c.clock.sec, c.clock.nanosec = divmod(ts, 1_000_000_000)
            clock_pub.publish(c)
            last_clock = ts
        pubs[topic].publish(raw)
        if stream is not None:
            stream.message(topic, raw, ts)
        sent += 1
    return sent


# --- live view (replay --foxglove) ---
def add_foxglove_args(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--foxglove", nargs="?", type=int, const=8765, default=None, metavar="PORT",
                    help="also stream the played messages to Foxglove on ws://HOST:PORT (default port 8765)")
    ap.add_argument("--foxglove-host", default="127.0.0.1", metavar="HOST",
                    help="address the live view binds (default 127.0.0.1: this machine only)")


def live_stream(args, info: dict):
    """The Foxglove stream for ``--foxglove`` (None without it), with the bag's own schemas."""
    if args.foxglove is None:
        return None
    from heli_ft_control.live.stream import LiveStream
    schemas = {t: (ty, text) for t, (ty, text) in info.items() if t != topics.CLOCK and text}
    try:
        stream = LiveStream(args.foxglove_host, args.foxglove, schemas=schemas)
    except Exception as exc:  # noqa: BLE001 - the SDK's bind error
        raise BagError(f"--foxglove: cannot serve on {args.foxglove_host}:{args.foxglove}: {exc}") from None
    print(f"replay: live view on ws://{args.foxglove_host}:{stream.port}", flush=True)
    return stream


EVAL_TOPICS = {topics.STATE, topics.COMMAND, topics.TRUTH, topics.REFERENCE, topics.STATUS, topics.ESTIMATE}


def observer_eval(args) -> int:
    """``--observer-eval``: the launcher's graph of one observer node (ros/launcher/observer_eval.py)
    fed the bag's state and commands step by step; its estimates go into a new bag."""
    from heli_ft_control.ros.launcher.observer_eval import ObserverEval, write_eval_bag

    src = Path(args.bag).resolve()
    msgs, info = read_raw(src, EVAL_TOPICS)
    tmp = tempfile.TemporaryDirectory(prefix="heli-observer-eval-")
    params, meta, dt_ns, folder = eval_setup(args, src, info, Path(tmp.name))
    states = [(ts, raw) for topic, ts, raw, _ in msgs if topic == topics.STATE]
    cmds = {step_of_cdr(raw, dt_ns): raw for topic, _, raw, _ in msgs if topic == topics.COMMAND}
    ev = ObserverEval(params, info, dt_ns, Path(tmp.name))
    code = 1
    try:
        why = ev.wait_ready()
        t0 = time.monotonic()
        why = why or ev.feed(states, cmds)
        if why:
            print(f"replay: error: {why}", file=sys.stderr)
            return code
        wall = time.monotonic() - t0
        write_eval_bag(folder, src, msgs, info, ev.estimates, {**meta, "observer_eval_of": str(src),
                                                               "config_yaml": params.read_text(),
                                                               "config_file": str(params)})
        old = {step_of_cdr(raw, dt_ns): raw for topic, _, raw, _ in msgs if topic == topics.ESTIMATE}
        same = sum(1 for k, raw in ev.estimates.items() if old.get(k) == raw)
        print(f"replay: observer re-evaluated on {len(states)} recorded steps in {wall:.2f} s; "
              f"{same} of {len(ev.estimates)} estimates identical to the recorded ones", flush=True)
        print(f"replay: new bag {folder}; compare with: evaluate {src} {folder}", flush=True)
        code = 0
        return code
    except KeyboardInterrupt:
        code = 130
        return code
    finally:
        for e in ev.stop():             # the observer process first, then our own node (Graph.stop)
            print(f"replay: {e}", file=sys.stderr)
        tmp.cleanup()


def eval_setup(args, src: Path, info: dict, tmp: Path):
    """The observer's parameter file (--params-file, else the bag's own, written to ``tmp``), the
    bag's metadata, the control period [ns] and the new bag's folder; BagError or ConfigError
    naming what is missing."""
    from heli_ft_control.bag.read import read_metadata
    from heli_ft_control.config import load_run_config
    for needed in (topics.STATE, topics.COMMAND):
        if needed not in info:
            raise BagError(f"{src}: --observer-eval needs topic {needed}, which the bag does not have")
    meta = read_metadata(src).get("heli_ft_control", {})
    if args.params_file:
        params = Path(args.params_file).resolve()
    elif meta.get("config_yaml"):
        params = tmp / "params.yaml"
        params.write_text(meta["config_yaml"])
    else:
        raise BagError(f"{src} does not embed its parameters; give --params-file")
    dt_ns = period_ns(load_run_config(params).control_period)
    name = src.name if src.is_dir() else src.stem
    out_dir = Path(args.out).resolve() if args.out else src.parent
    if out_dir.exists() and not out_dir.is_dir():
        raise BagError(f"--out {out_dir} is a file, not a folder")
    folder = out_dir / f"{name}-observer-eval"
    n = 1
    while folder.exists():
        n += 1
        folder = out_dir / f"{name}-observer-eval-{n}"
    return params, meta, dt_ns, folder


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="replay", description="Replay a bag with its recorded timing and /clock, "
                                 "or re-run the observer on its recorded data (--observer-eval).")
    ap.add_argument("bag", help="run folder (rosbag2 MCAP) or .mcap file")
    ap.add_argument("--rate", type=float, default=1.0, help="playback rate factor (default 1.0)")
    ap.add_argument("--loop", action="store_true", help="play again and again")
    ap.add_argument("--start-offset", type=float, default=0.0, help="skip the first S seconds of bag time")
    ap.add_argument("--topics", nargs="+", default=None, help="replay only these topics")
    ap.add_argument("--remap", nargs="+", default=[], metavar="FROM:=TO", help="publish FROM on TO")
    ap.add_argument("--no-clock", action="store_true", help="do not publish /clock")
    ap.add_argument("--wait-for-subscribers", action="store_true",
                    help="start once every replayed topic has a subscriber (30 s at most)")
    ap.add_argument("--delay", type=float, default=0.5, help="wall seconds to wait before the first message")
    add_foxglove_args(ap)
    ap.add_argument("--observer-eval", action="store_true", help="re-run the observer on the recorded data")
    ap.add_argument("--params-file", default=None, help="--observer-eval: observer parameters (default: the bag's)")
    ap.add_argument("--out", default=None, help="--observer-eval: folder for the new bag (default: beside BAG)")
    args = ap.parse_args(argv)
    if not args.rate > 0:
        ap.error(f"--rate must be > 0, got {args.rate}")
    if not (math.isfinite(args.rate) and math.isfinite(args.start_offset) and args.start_offset >= 0):
        ap.error(f"--start-offset must be a finite number >= 0, got {args.start_offset}"
                 if math.isfinite(args.rate) else f"--rate must be finite, got {args.rate}")
    if not (math.isfinite(args.delay) and args.delay >= 0):
        ap.error(f"--delay must be a finite number >= 0, got {args.delay}")
    if not args.observer_eval:
        for opt in ("params_file", "out"):
            if getattr(args, opt) is not None:
                ap.error(f"--{opt.replace('_', '-')} is an option of --observer-eval (give --observer-eval too)")
    try:
        parse_remaps(args.remap)
    except BagError as exc:
        ap.error(str(exc))
    if args.foxglove is not None and not 1 <= args.foxglove <= 65535:
        ap.error(f"--foxglove port must be in 1..65535, got {args.foxglove}")
    if args.foxglove is not None and args.observer_eval:
        ap.error("--foxglove streams a replay; it does not combine with --observer-eval")
    import os

    from heli_ft_control.ros.domain import dds_defaults
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    dds_defaults(os.environ)
    try:
        code = observer_eval(args) if args.observer_eval else play(args)
    except (BagError, ConfigError) as exc:
        print(f"replay: error: {exc}", file=sys.stderr)
        code = 2
    return finish(code)     # after a DDS teardown: exit now, skipping finalization (ros/shutdown.py)


if __name__ == "__main__":
    sys.exit(main())
