"""A user's process in place of a built-in node (docs/CONTRACT.md), and the explanation of its failures."""
from __future__ import annotations

import re
import shlex
import signal
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from heli_ft_control.ros.launcher.processes import STOP_TIMEOUT, signal_name, wait_for_bag
from heli_ft_control.status import Cause

if TYPE_CHECKING:
    from heli_ft_control.ros.launcher.processes import NodeProcesses
    from heli_ft_control.ros.launcher.run import RunOutcome

# A user's controller or observer process runs in place of the built-in node of that role
# (docs/CONTRACT.md). The launcher starts it exactly as given, adds no ROS arguments, and
# gives it the run's parameter file, role and label in its environment.
EXTERNAL_ROLES = ("controller", "observer")
EXTERNAL_OUTPUT = {"controller": "/heli/actuator_cmd", "observer": "/heli/disturbance/estimate"}


@dataclass
class ExternalNode:
    """A user's process for ``role``: ``command`` as typed (one string), its run shown as ``label``."""

    role: str
    command: str
    label: str

    def words(self, env: dict[str, str]) -> list[str]:
        """The command split like a POSIX shell would, with $NAME / ${NAME} taken from ``env``."""
        def sub(m: re.Match) -> str:
            name = m.group(1) or m.group(2)
            return env.get(name, m.group(0))
        return [re.sub(r"\$(?:\{([A-Za-z_][A-Za-z0-9_]*)\}|([A-Za-z_][A-Za-z0-9_]*))", sub, w)
                for w in shlex.split(self.command)]

    def who(self) -> str:
        return f"external {self.role} '{self.label}' ({self.command})"


def external_environment(env: dict[str, str], ext: ExternalNode, params: Path) -> dict[str, str]:
    """The environment of a user's process: the graph's (ROS_DOMAIN_ID, discovery range) plus
    HELI_PARAMS_FILE, HELI_ROLE and HELI_LABEL; Python output unbuffered so its log is current."""
    out = dict(env)
    out.update(HELI_PARAMS_FILE=str(params), HELI_ROLE=ext.role, HELI_LABEL=ext.label, PYTHONUNBUFFERED="1")
    return out


class ExternalGuard:
    """Ends a run whose external node publishes invalid commands, and names it.

    The plant rejects a NaN/Inf or out-of-range command and holds the last valid one; a
    benchmark run flown on held commands is not comparable, so once /heli/status reports a
    rejected command the launcher stops the plant, publishes FAILED with the cause on
    /heli/status (recorded in the bag) and lets the recorder close the bag.
    """

    def __init__(self, node, external: dict[str, ExternalNode]) -> None:
        from heli_msgs.msg import RunStatus

        from heli_ft_control import topics
        from heli_ft_control.ros.qos import LATCHED_QOS
        self.node = node
        self.external = external
        self.RunStatus = RunStatus
        self.status_pub = node.create_publisher(RunStatus, topics.STATUS, LATCHED_QOS)

    def check(self, st) -> str | None:
        """A message naming the external node and the cause if the run must end now, else None."""
        if st is None:
            return None
        ctrl = self.external.get("controller")
        if ctrl is not None and st.rejected_commands > 0 and st.cause == Cause.REJECTED_INPUT:
            return (f"{ctrl.who()} published invalid commands: the plant rejected {st.rejected_commands} "
                    f"/heli/actuator_cmd message(s) (NaN/Inf or beyond command_range) by t = {st.sim_time:.3f} s"
                    + (f": {st.reason}" if st.reason else ""))
        return None

    def qos_warnings(self) -> list[str]:
        """Publishers of an external node's output that the recorder cannot record (VOLATILE)."""
        from rclpy.qos import DurabilityPolicy
        out = []
        for role, ext in self.external.items():
            topic = EXTERNAL_OUTPUT[role]
            for info in self.node.get_publishers_info_by_topic(topic):
                if info.qos_profile.durability != DurabilityPolicy.TRANSIENT_LOCAL:
                    out.append(f"{ext.who()} offers {topic} with durability {info.qos_profile.durability.name}: "
                               "the recorder asks for TRANSIENT_LOCAL and does not record it (docs/CONTRACT.md)")
        return out

    def end_run(self, nodes: "NodeProcesses", st, reason: str, bag_folder: Path, interrupted: list) -> None:
        """Stop the plant, publish FAILED with ``reason``, wait for the recorder to close the bag."""
        from rclpy.duration import Duration
        plant = nodes.procs["plant"]
        if plant.poll() is None:
            plant.send_signal(signal.SIGINT)
            try:
                plant.wait(timeout=STOP_TIMEOUT)
            except subprocess.TimeoutExpired:
                pass
        msg = self.RunStatus(state=self.RunStatus.FAILED, cause=int(Cause.REJECTED_INPUT), node="controller",
                             reason=reason[:1000], step=st.step, sim_time=st.sim_time,
                             wall_time=st.wall_time, rejected_commands=st.rejected_commands,
                             late_commands=st.late_commands)
        msg.header.stamp = st.header.stamp
        self.status_pub.publish(msg)
        try:
            self.status_pub.wait_for_all_acked(Duration(seconds=2.0))
        except Exception:  # noqa: BLE001 - best effort: the bag is closed on SIGINT anyway
            pass
        wait_for_bag(nodes, bag_folder, interrupted)


def explain_external(out: "RunOutcome", external: dict[str, ExternalNode], nodes: "NodeProcesses",
                     started: bool) -> None:
    """Rewrite a failed run's message so that it names the external node and the cause.

    By lookup of the run's cause and the node it concerns (``out.cause``, ``out.node``: from
    the plant's final RunStatus, or the launcher's own NODE_DIED), never by reading words."""
    if out.status != "failed" or not external:
        return
    for role, ext in external.items():
        log = nodes.log(role)
        if out.cause == Cause.NODE_DIED and out.node == role:
            when = "during the run" if started else "before the first step"
            code = nodes.procs[role].returncode
            out.message = (f"{ext.who()} died ({signal_name(code if code is not None else 1)}) {when}"
                           + (f": {out.detail}" if out.detail else "") + f" (its log: {log})")
            return
        if out.cause == Cause.NOT_READY and role in out.node.split(","):
            out.message = (f"{ext.who()} never reported ready: no '{role}' on /heli/ready within {out.timeout:g} s "
                           f"(it must subscribe its inputs, open its publishers and then publish '{role}' on "
                           f"/heli/ready; docs/CONTRACT.md) (its log: {log})")
            return
        if out.cause == Cause.INPUT_TIMEOUT and out.node == "controller":
            step, t = out.step, out.step * out.control_period
            if role == "controller":
                out.message = (f"{ext.who()} stopped answering: no /heli/actuator_cmd for step {step} "
                               f"(t = {t:.3f} s) within {out.timeout:g} s (its log: {log})")
                return
            if role == "observer":
                if out.invalid_estimate:
                    out.message = (f"{ext.who()} published invalid estimates: its last "
                                   f"/heli/disturbance/estimate is not finite, so the controller rejected it and had none "
                                   f"for step {step} (t = {t:.3f} s) within {out.timeout:g} s (its log: {log})")
                else:
                    out.message = (f"{ext.who()} stopped answering: no command for step {step} "
                                   f"(t = {t:.3f} s) within {out.timeout:g} s because the controller waits for "
                                   f"/heli/disturbance/estimate of that step (its log: {log})")
                return
