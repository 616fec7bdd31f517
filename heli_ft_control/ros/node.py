"""Shared plumbing of the nodes: parameter declaration from the schema, stamps, input checks, main()."""
from __future__ import annotations

import os
import signal
import struct
import sys
import threading
from typing import Any, Callable

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String

from heli_ft_control import topics
from heli_ft_control.config import common_check, parse_cpus
from heli_ft_control.errors import ConfigError
from heli_ft_control.ros.orphans import remove_launcher_shm, watch_launcher
from heli_ft_control.ros.qos import LATCHED_QOS
from heli_ft_control.ros.shutdown import finish, teardown
from heli_ft_control.schema import ROS_BUILTIN, check_value, node_params
from heli_ft_control.stamps import NS_PER_S, period_ns, split_ns, step_ns, step_of_ns

# Inputs with any value beyond this magnitude are rejected as out of range (no physical
# state, reference, estimate or command of this testbed comes near it).
INPUT_RANGE = 1e6


class HeliNode(Node):
    """A node whose parameters are exactly ``config.node_params(name)``, validated at start."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.values = self._declare_and_read(name)
        self.exit_code = 0
        self.rejected = 0
        if "rt_priority" in self.values:
            self.scheduling = apply_scheduling(self.values["rt_priority"], self.values["rt_policy"],
                                               self.values["cpus"])
            if self.scheduling:
                self.get_logger().info(f"scheduling: {self.scheduling}")

    def _declare_and_read(self, name: str) -> dict[str, Any]:
        values: dict[str, Any] = {}
        declared = set()
        for p in node_params(name):
            desc = ParameterDescriptor(description=f"{p.description} [{p.unit}]", read_only=True, dynamic_typing=True)
            if p.kind == "float" and p.lo is not None:
                desc.floating_point_range = [FloatingPointRange(from_value=float(p.lo), to_value=float(p.hi), step=0.0)]
            elif p.kind == "int" and p.lo is not None:
                desc.integer_range = [IntegerRange(from_value=int(p.lo), to_value=int(p.hi), step=0)]
            if p.choices:
                desc.additional_constraints = f"one of {list(p.choices)}"
            elif p.kind == "float_list":
                desc.additional_constraints = f"{p.length} numbers in [{p.lo}, {p.hi}]"
            declared.add(p.name)
            try:
                raw = self.declare_parameter(p.name, p.default, desc).value
            except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
                raise ConfigError(f"parameter '{p.name}': {exc}") from None
            values[p.name] = check_value(p, list(raw) if isinstance(raw, (list, tuple)) or hasattr(raw, "tolist") else raw, "")
        unknown = [k for k in self._parameter_overrides if k not in declared and k not in ROS_BUILTIN
                   and not k.startswith("qos_overrides.")]
        if unknown:
            raise ConfigError(f"unknown parameter(s) for node '{name}': {', '.join(sorted(unknown))}")
        common_check(values)
        return values

    @property
    def dt(self) -> float:
        return self.values["control_period"]

    @property
    def dt_ns(self) -> int:
        return period_ns(self.values["control_period"])

    def step_of(self, stamp) -> int:
        """Lockstep index of a header stamp (t_k = k * control_period)."""
        return step_of_ns(stamp.sec * NS_PER_S + stamp.nanosec, self.dt_ns)

    def stamp_of(self, k: int, stamp) -> None:
        stamp.sec, stamp.nanosec = split_ns(step_ns(k, self.dt_ns))

    def wall_timer(self, period: float, callback):
        """A timer on the steady clock: fires even before /clock starts under use_sim_time."""
        return self.create_timer(period, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def announce_ready(self) -> None:
        """Tell the plant (latched /heli/ready) that this node's endpoints are up; then lower
        the node's CPU priority if its ``nice`` parameter says so (only now: during start-up
        it competes like any node, so that it is not the last of the graph to be ready)."""
        pub = getattr(self, "_ready_pub", None)
        if pub is None:
            pub = self._ready_pub = self.create_publisher(String, topics.READY, LATCHED_QOS)
        pub.publish(String(data=self.get_name()))
        if (self.values.get("nice") and not self.values.get("rt_priority")
                and not getattr(self, "_reniced", False)):
            self._reniced = True
            renice_threads(self.values["nice"])

    def ready_when(self, publishers, needed_topics) -> None:
        """Announce ready once every publisher has a subscriber and every needed topic a publisher."""
        def check() -> None:
            if (all(p.get_subscription_count() >= 1 for p in publishers)
                    and all(self.count_publishers(t) >= 1 for t in needed_topics)):
                timer.cancel()
                self.announce_ready()
        timer = self.wall_timer(0.05, check)

    def read_input(self, reader, raw: bytes, what: str):
        """``reader.read(raw)`` (a CdrReader), or None after rejecting a message too short for
        its type ("malformed CDR"): a bad message is counted, it never ends the node."""
        try:
            return reader.read(raw)
        except (struct.error, IndexError):
            self.reject(f"{what}: malformed CDR ({len(raw)} bytes)")
            return None

    def reject(self, what: str) -> None:
        self.rejected += 1
        if self.rejected <= 10 or self.rejected % 100 == 0:
            self.get_logger().warning(f"rejected {what} (rejected so far: {self.rejected})")


STOP = threading.Event()
POLL = 0.1


def running() -> bool:
    return rclpy.ok() and not STOP.is_set()


def spin_once(executor, timeout_sec: float) -> None:
    """executor.spin_once for at most POLL seconds; ExternalShutdownException once stopping."""
    if STOP.is_set():
        raise ExternalShutdownException()
    try:
        executor.spin_once(timeout_sec=min(max(timeout_sec, 0.0), POLL))
    except RuntimeError:
        if running():
            raise
        raise ExternalShutdownException() from None
    if STOP.is_set():
        raise ExternalShutdownException()


def thread_ids() -> list[int]:
    """Every thread of this process (Python's and the middleware's); [0] (this one) without /proc."""
    try:
        return [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        return [0]


def renice_threads(increment: int) -> None:
    """Add ``increment`` to the niceness of every thread of this process (threads started
    later inherit it). Raising niceness needs no privilege."""
    for tid in thread_ids():
        try:
            os.setpriority(os.PRIO_PROCESS, tid, min(19, os.getpriority(os.PRIO_PROCESS, tid) + increment))
        except (AttributeError, OSError):
            pass


def apply_scheduling(priority: int, policy: str, cpus: str) -> str:
    """Put every thread of this process (threads started later inherit it) on ``cpus`` and,
    with ``priority`` > 0, under SCHED_FIFO / SCHED_RR at that priority (docs/GRAPH.md,
    "Real-time runs"). Returns what was set ('' for nothing); ConfigError if it is not
    permitted (a real-time policy needs CAP_SYS_NICE) or the CPUs are not available."""
    done = []
    if cpus:
        mask = parse_cpus(cpus)
        for tid in thread_ids():
            try:
                os.sched_setaffinity(tid, mask)
            except OSError as exc:
                if tid == os.getpid():
                    raise ConfigError(f"parameter 'cpus': cannot set the CPU affinity {sorted(mask)}: {exc.strerror}") from None
        done.append(f"CPUs {','.join(str(c) for c in sorted(mask))}")
    if priority > 0:
        pol = os.SCHED_FIFO if policy == "fifo" else os.SCHED_RR
        for tid in thread_ids():
            try:
                os.sched_setscheduler(tid, pol, os.sched_param(priority))
            except PermissionError:
                raise ConfigError(f"parameter 'rt_priority': SCHED_{policy.upper()} at priority {priority} is not "
                                  "permitted (it needs root or CAP_SYS_NICE; 0 = the normal scheduler)") from None
            except OSError:
                pass            # a thread that ended meanwhile
        done.append(f"SCHED_{policy.upper()} priority {priority}")
    return ", ".join(done)


def helper_node(owner: Node, suffix: str) -> Node:
    """A second node of ``owner``'s process, named ``<owner's name>_<suffix>`` explicitly.

    A ``__node`` remap given to the process (``-r __node:=other``, or ros2 launch's ``name=``)
    is a global argument that would rename every node of the process to the same name; the
    helper's own (local) ``__node`` remap takes precedence over it, so only the owner is
    renamed. Topic and namespace remaps still apply to the helper."""
    name = f"{owner.get_name()}_{suffix}"
    return Node(name, namespace=owner.get_namespace(), context=owner.context,
                cli_args=["--ros-args", "-r", f"__node:={name}"])


def make_executor():
    """The events executor where available (faster for this graph than the default, docs/PERFORMANCE.md);
    ``HELI_EXECUTOR=single`` selects the default SingleThreadedExecutor."""
    if os.environ.get("HELI_EXECUTOR") == "single":
        return SingleThreadedExecutor()
    try:
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    except Exception:  # noqa: BLE001 - older rclpy
        return SingleThreadedExecutor()


def _destroy_helpers(node):
    """The teardown step that destroys a node's helper nodes (``helpers``), before the node itself."""
    helpers = list(getattr(node, "helpers", ()) or ())
    if not helpers:
        return None

    def destroy() -> None:
        for h in helpers:
            h.destroy_node()
    return destroy


def _request_stop(signum, frame) -> None:  # noqa: ARG001 - signal handler signature
    STOP.set()


def run_node(factory: Callable[[], HeliNode], name: str, args: list[str] | None = None,
             body: Callable[[HeliNode, Any], None] | None = None) -> int:
    """Standard main: init, build (ConfigError -> exit 2 before anything starts), spin, shut down.

    A normal exit ends the process here (ros/shutdown.py finish: no interpreter
    finalization); an unexpected exception propagates to its traceback as usual.
    """
    return finish(_run_node(factory, name, args, body))


def _run_node(factory: Callable[[], HeliNode], name: str, args: list[str] | None = None,
              body: Callable[[HeliNode, Any], None] | None = None) -> int:
    """run_node without the final exit.

    The exit is bounded (docs/GRAPH.md, "Exit and shutdown"): once the work is done the
    node's files are closed first (``on_exit``: the recorder's bag), then the executor, the
    node and the context are torn down under ros/shutdown.py's guards, so a middleware that
    does not let go cannot keep the process alive.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, _request_stop)
    signal.signal(signal.SIGTERM, _request_stop)
    watch_launcher(STOP)
    node = None
    executor = None
    code = 1                    # an unexpected exception: its traceback, then exit 1
    try:
        try:
            node = factory()
        except ConfigError as exc:
            print(f"{name}: error: {exc}; not started", file=sys.stderr, flush=True)
            code = 2
            return code
        executor = make_executor()
        executor.add_node(node)
        if body is None:
            while running() and node.exit_code == 0:
                spin_once(executor, POLL)
        else:
            body(node, executor)
        code = node.exit_code
        return code
    except (KeyboardInterrupt, ExternalShutdownException):
        code = node.exit_code if node is not None else 0
        return code
    finally:
        try:
            on_exit = getattr(node, "on_exit", None)
            if on_exit is not None:
                on_exit()
        finally:
            teardown(name, code, node=node, executor=executor, extra=_destroy_helpers(node))
            remove_launcher_shm()
