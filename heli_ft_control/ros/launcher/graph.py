"""What every graph the launcher runs is made of: its processes and the launcher's own participant.

``run_graph`` (the five nodes and the status watcher) and ``replay --observer-eval`` (one
observer and the node that feeds it) start and stop their graphs through :class:`Graph`.
"""
from __future__ import annotations

from pathlib import Path

from heli_ft_control.ros.launcher.processes import STOP_TIMEOUT, NodeProcesses


class LauncherNode:
    """The launcher's own DDS participant on a graph's domain: an rclpy node on a context of
    its own, spun by its own executor. rclpy installs no signal handlers for it: the launcher
    handles SIGINT and SIGTERM itself (it stops the graph in order). ``label`` names it in the
    warning of a teardown that did not finish in time."""

    def __init__(self, domain_id: int, name: str, label: str) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        self.label = label
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin(self, timeout: float) -> None:
        self.executor.spin_once(timeout_sec=timeout)

    def close(self) -> None:
        """Tear the participant down, bounded in time (ros/shutdown.py close_bounded)."""
        from heli_ft_control.ros.shutdown import close_bounded, middleware_down
        close_bounded(self.label, lambda: middleware_down(node=self.node, executor=self.executor, context=self.context))


class Graph:
    """One graph: its processes (:attr:`nodes`) and the launcher's participant on its domain
    (:attr:`participant`, set once it is created), stopped together by :meth:`stop`."""

    def __init__(self, logs: Path, env: dict[str, str]) -> None:
        self.nodes = NodeProcesses(logs, env)
        self.participant: LauncherNode | None = None

    def stop(self, timeout: float = STOP_TIMEOUT) -> list[str]:
        """Stop the processes (NodeProcesses.stop: their messages), then close the participant,
        then remove the shared memory the processes left that no live process uses."""
        errors = self.nodes.stop(timeout=timeout)
        if self.participant is not None:
            self.participant.close()
        # again, now that the participant is gone: segments it still mapped as a reader of a killed node
        self.nodes.shm_removed += self.nodes.cleanup_shm(own_participants_closed=True)
        return errors
