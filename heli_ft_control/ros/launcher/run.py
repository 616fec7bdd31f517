"""``run_graph``: one graph run, from starting its processes to a closed bag."""
from __future__ import annotations

import math
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from heli_ft_control import topics
from heli_ft_control.ros.launcher.external import (
    ExternalGuard,
    ExternalNode,
    explain_external,
    external_environment,
)
from heli_ft_control.ros.launcher.graph import Graph
from heli_ft_control.ros.launcher.plan import RunPlan
from heli_ft_control.ros.launcher.processes import NodeProcesses, last_error_line, signal_name, wait_for_bag
from heli_ft_control.ros.launcher.watcher import WATCHER, StatusWatcher
from heli_ft_control.status import EXIT_OF_STATE, STATE_OF_EXIT, TIMING_INVALID, Cause, ExitCode, RunState
from heli_ft_control.topics import NODES


@dataclass
class RunOutcome:
    """How one graph run ended: status is finished, diverged, failed, interrupted or timing-invalid
    (a real-time run whose plant judged its missed deadlines beyond realtime_max_late_fraction;
    ``message`` then also says whether it finished or diverged)."""

    mode: str
    folder: Path
    status: str = "unknown"
    message: str = ""
    wall: float = 0.0
    sim: float = 0.0
    node_errors: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    shm_removed: list[str] = field(default_factory=list)   # /dev/shm files the nodes left, removed
    killed: list[str] = field(default_factory=list)        # nodes that ended by a signal
    # the structured cause (status.Cause) and what it concerns: the plant's final RunStatus, or
    # the launcher's own NODE_DIED / INTERRUPTED; explanations look these up (launcher/external.py)
    cause: Cause = Cause.NONE
    node: str = ""                  # the node(s) the cause concerns
    detail: str = ""                # the last error line of a dead node's log, for the user
    step: int = 0                   # the last step the plant completed
    control_period: float = 0.0     # [s], from the run's parameters
    timeout: float = 0.0            # the plant's command_timeout [s], from the run's parameters
    invalid_estimate: bool = False  # the last estimate in the bag has a NaN/Inf (a controller rejects it)

    def report(self) -> list[str]:
        """What the user is told of the run's end: how it ended, node errors, warnings, the
        shared memory its processes left (removed)."""
        rtf = f", {self.sim / self.wall:.2f}x real time" if self.wall > 0 and self.sim > 0 else ""
        lines = [f"{self.message} ({self.sim:.2f} s simulated in {self.wall:.2f} s wall{rtf})", *self.node_errors]
        if self.status == TIMING_INVALID:
            lines.append("a timing-invalid run is not a result of the controller (docs/GRAPH.md, \"Real-time runs\")")
        lines += [f"warning: {w}" for w in self.warnings]
        if self.shm_removed:
            lines.append(f"removed {len(self.shm_removed)} Fast DDS shared-memory file(s) that the run's nodes left "
                         "in /dev/shm" + (" (killed: " + ", ".join(self.killed) + ")" if self.killed else ""))
        return lines


def ended_by_status(st, bag_folder: Path) -> int | None:
    """Event-driven end: once the plant's final status is out and the recorder has closed the
    bag, the run is over; the plant's exit code for that status (None: not over yet). The
    plant is then stopped with the others instead of lingering in its send-acknowledgement
    wait."""
    if st is not None and st.state in (RunState.FINISHED, RunState.DIVERGED, RunState.FAILED) \
            and (bag_folder / "metadata.yaml").exists():
        if st.cause == Cause.TIMING:
            return int(ExitCode.TIMING_INVALID)
        return int(EXIT_OF_STATE[RunState(st.state)])
    return None


def run_graph(plan: RunPlan, env: dict[str, str], domain: int, interrupted: list,
              on_progress: Callable[[float, float], None] | None = None) -> RunOutcome:
    """Run the five nodes of ``plan`` until the plant ends the run; the bag lands in ``plan.bag``.

    The plan's parameter file is written here, once, with the launcher's status watcher
    among the plant's peers (``WATCHER``). ``plan.commands`` replaces a node's executable
    (name -> command); ``plan.external`` replaces a node by a user's process
    (docs/CONTRACT.md). ``interrupted`` is a list that a signal handler appends to.
    ``plan.extra`` are further processes on the graph's domain (name -> command, e.g. the
    Foxglove bridge): started before the nodes, stopped with them; their death does not end
    the run but is reported. Every process is stopped, and the plan's live feed removed,
    before this returns.
    """
    external = {plan.external.role: plan.external} if plan.external is not None else {}
    out = RunOutcome(mode=plan.label, folder=plan.bag)
    params = plan.write(peers=(WATCHER,))
    graph = Graph(plan.logs, env)
    st = None
    t0 = time.monotonic()
    try:
        if not _start(graph.nodes, plan, params, env, external, out):
            return out
        graph.participant = watcher = StatusWatcher(domain)
        guard = ExternalGuard(watcher.node, external) if external else None
        st, plant_code = _watch(graph.nodes, watcher, guard, plan, out, interrupted, on_progress)
        if plant_code is not None:
            _explain_plant_end(out, plant_code, st, graph.nodes)
            # the recorder closes the bag by itself once the graph is quiet after the final status
            wait_for_bag(graph.nodes, plan.bag, interrupted)
        if st is not None:
            out.sim, out.wall, out.step = st.sim_time, st.wall_time, int(st.step)
    finally:
        out.node_errors.extend(graph.stop())
        out.shm_removed = list(graph.nodes.shm_removed)
        out.killed = graph.nodes.killed()
        plan.remove_live_feed()
    _exit_errors(out, graph.nodes, plan.extra)
    out.wall = out.wall or (time.monotonic() - t0)
    if external:
        _run_facts(out, params, plan.bag)
        explain_external(out, external, graph.nodes, started=st is not None)
    return out


def _start(nodes: NodeProcesses, plan: RunPlan, params: Path, env: dict[str, str],
           external: dict[str, ExternalNode], out: RunOutcome) -> bool:
    """Start the extra processes, then the five nodes in order; False (``out`` says why) if a
    user's process could not be started."""
    for name, command in plan.extra.items():
        nodes.start(name, params, command)
    for name in NODES:
        if name not in external:
            nodes.start(name, params, plan.commands.get(name))
            continue
        ext = external[name]
        xenv = external_environment(env, ext, params)
        try:
            nodes.start_external(name, ext.words(xenv), xenv)
        except (OSError, ValueError) as exc:
            out.status, out.message = "failed", f"{ext.who()} could not be started: {exc}"
            return False
    return True


def _watch(nodes: NodeProcesses, watcher: StatusWatcher, guard: ExternalGuard | None, plan: RunPlan,
           out: RunOutcome, interrupted: list, on_progress) -> tuple:
    """Follow the run until it ends: (the last status, the plant's exit code, or None if the
    run ended otherwise: interrupted, a rejected external command, a dead node; ``out`` says how)."""
    qos_checked = False
    plant = nodes.procs["plant"]
    while True:
        watcher.spin(0.1)
        nodes.note_shm()
        st = watcher.status
        if st is not None and st.wall_time > 0 and on_progress is not None:
            on_progress(st.sim_time, st.wall_time)
        if interrupted:
            out.status, out.message, out.cause = "interrupted", "interrupted by the user (Ctrl-C)", Cause.INTERRUPTED
            return st, None
        if guard is not None:
            if not qos_checked and st is not None and st.state == 0:
                qos_checked = True
                out.warnings.extend(guard.qos_warnings())
            why = guard.check(st)
            if why:
                out.status, out.message, out.cause, out.node = "failed", why, Cause.REJECTED_INPUT, "controller"
                guard.end_run(nodes, st, why, plan.bag, interrupted)
                return st, None
        dead = nodes.dead(exclude=("plant",) + tuple(plan.extra))
        if dead and plant.poll() is None:
            n, code = dead[0]
            why = last_error_line(nodes.log(n))
            out.status, out.cause, out.node, out.detail = "failed", Cause.NODE_DIED, n, why
            out.message = f"node '{n}' died ({signal_name(code)}) during the run" + (f": {why}" if why else "")
            return st, None
        plant_code = plant.poll()
        if plant_code is None:
            plant_code = ended_by_status(st, plan.bag)
        if plant_code is not None:
            return st, plant_code


def _explain_plant_end(out: RunOutcome, plant_code: int, st, nodes: NodeProcesses) -> None:
    """The outcome of a run the plant ended, from its exit code and its final status."""
    state = STATE_OF_EXIT.get(plant_code, RunState.FAILED)
    if plant_code == ExitCode.TIMING_INVALID and st is not None and st.state in (RunState.FINISHED,
                                                                                RunState.DIVERGED):
        state = RunState(st.state)
    out.status = state.label
    if st is not None and st.state == state:
        out.cause, out.node = Cause(st.cause), st.node
    if out.cause == Cause.TIMING:       # its own status; the reason says how the run ended
        out.status, out.message = TIMING_INVALID, st.reason
    elif state is RunState.FINISHED:
        out.message = "finished"
    elif state is RunState.DIVERGED:
        out.message = st.reason if st is not None and st.reason else last_error_line(nodes.log("plant"))
    else:
        why = (st.reason if st is not None and st.state == RunState.FAILED and st.reason
               else last_error_line(nodes.log("plant")))
        out.message = f"node 'plant' ended with {signal_name(plant_code)}" + (f": {why}" if why else "")


def _exit_errors(out: RunOutcome, nodes: NodeProcesses, extra: dict[str, list[str]]) -> None:
    """Report a recorder or an extra process that ended badly (the run's own end is reported already)."""
    rec = nodes.procs.get("recorder")
    if rec is not None and rec.returncode not in (0, None) and not out.message.startswith("node 'recorder' died"):
        out.node_errors.append(f"node 'recorder' ended with {signal_name(rec.returncode)}: "
                               f"{last_error_line(nodes.log('recorder'))}")
    for name in extra:
        code = nodes.procs[name].returncode
        if code not in (0, None, -signal.SIGINT):
            out.node_errors.append(f"'{name}' ended with {signal_name(code)}: {last_error_line(nodes.log(name))}")


def _run_facts(out: RunOutcome, params: Path, bag_folder: Path) -> None:
    """What an explanation needs beyond the status: the plant's timing parameters and the
    last estimate in the closed bag (what the controller had to reject, if it is not finite)."""
    from heli_ft_control.config import read_param_file, resolve
    try:
        plant = resolve(read_param_file(params), "plant")
        out.control_period, out.timeout = float(plant["control_period"]), float(plant["command_timeout"])
    except Exception:  # noqa: BLE001 - the parameters were checked before the run; a bare explanation then
        pass
    if out.cause == Cause.INPUT_TIMEOUT and (bag_folder / "metadata.yaml").exists():
        try:
            from heli_ft_control.bag.read import last_message
            est = last_message(bag_folder, topics.ESTIMATE)
            if est is not None:
                values = [float(v) for k, vs in est.items() if k.startswith(("force", "moment"))
                          for v in (vs if isinstance(vs, (list, tuple)) else [vs])]
                out.invalid_estimate = not all(math.isfinite(v) for v in values)
        except Exception:  # noqa: BLE001 - an unreadable bag: no finding
            pass
