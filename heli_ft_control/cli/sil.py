"""``sil``: start the whole graph for one controller (or all three, one after the other).

sil [--controller ft_do|ft|bs|all] [--seed N] [--config FILE | --scenario NAME] [--duration S] [--out DIR]
    [--realtime [--rt-priority N] [--rt-policy fifo|rr] [--cpus LIST]] [--timeout S] [--progress auto|always|never] [--node-command NODE=COMMAND ...]
    [--foxglove [PORT]] [--foxglove-host HOST]
    [--controller-node "COMMAND ..." [--label NAME]] [--observer-node "COMMAND ..." [--label NAME]]

``--controller-node`` / ``--observer-node`` add a run in which a user's process takes the
place of the built-in controller (or observer), in the same lockstep graph; its run is
shown as NAME in the bag, the table and ``evaluate`` (docs/CONTRACT.md).

Each graph runs on its own free ROS_DOMAIN_ID (unless ROS_DOMAIN_ID is set) with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (unless set). Runs land in
``<out>/<batch>/<mode>/`` (rosbag2 MCAP), node logs in ``<out>/<batch>/logs/``, the
comparison table in ``<out>/<batch>/table.{md,csv,json}``; ``<out>/latest`` points at the
batch. ``--foxglove`` also streams each graph live to Foxglove (docs/GRAPH.md, "Live
view"). Exit status: 0 all runs finished, 1 a run diverged or failed (the message names the
node and the reason), 2 bad arguments or parameters (nothing started), 130 interrupted.
If the recorder died and left its bag unclosed, the bag is recovered into
``<out>/<batch>/<mode>-recovered/`` (the original is kept) and the table uses that copy.
"""
from __future__ import annotations

import argparse
import os
import re
import shlex
import shutil
import socket
import sys
import time
from pathlib import Path

from heli_ft_control.analysis.report import comparison, console_table, run_label, write_tables
from heli_ft_control.bag.timing import format_timing
from heli_ft_control.config import COMMON, SCHEMA_BY_NAME, RunConfig, check_value, default_config_path, load_run_config, parse_cpus
from heli_ft_control.control.controllers import MODES
from heli_ft_control.control.laws import PAPER
from heli_ft_control.control.plugins import check_controller
from heli_ft_control.errors import ConfigError
from heli_ft_control.ros.domain import dds_defaults, graph_environment
from heli_ft_control.ros.launcher.batch import Domains, Flown, batch_folder, make_batch, read_bags, recover_unclosed, stop_requests
from heli_ft_control.ros.launcher.external import ExternalNode
from heli_ft_control.ros.launcher.plan import RunPlan, live_feed_path, plan_run, scenario_params
from heli_ft_control.ros.launcher.processes import executable
from heli_ft_control.ros.launcher.run import RunOutcome, run_graph
from heli_ft_control.topics import NODES


class Progress:
    """One-line progress bar on stderr (simulated time and real-time factor)."""

    def __init__(self, when: str, label: str, duration: float) -> None:
        self.enabled = when == "always" or (when == "auto" and sys.stderr.isatty())
        self.label = label
        self.duration = duration
        self.last = 0.0

    def update(self, sim: float, wall: float) -> None:
        if not self.enabled or time.monotonic() - self.last < 0.2:
            return
        self.last = time.monotonic()
        frac = min(1.0, sim / self.duration) if self.duration else 1.0
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        rtf = sim / wall if wall > 0 else 0.0
        sys.stderr.write(f"\r{self.label:<6} [{bar}] {sim:6.2f}/{self.duration:g} s sim  {rtf:5.2f}x real time ")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


# ---------------------------------------------------------------- external nodes (docs/CONTRACT.md)
LABEL_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.+-]{0,63}$")
RESERVED_LABELS = set(MODES) | {"all", "logs", "latest", "evaluation"}


class _External(argparse.Action):
    """--controller-node / --observer-node CMD: one more run, in the order given."""

    def __call__(self, parser, namespace, values, option_string=None):
        role = "controller" if option_string == "--controller-node" else "observer"
        namespace.external = list(namespace.external or []) + [[role, values, None]]


class _Label(argparse.Action):
    """--label NAME: the name of the run of the --controller-node/--observer-node just before."""

    def __call__(self, parser, namespace, values, option_string=None):
        if not namespace.external:
            parser.error("--label names the run of the --controller-node or --observer-node given before it")
        if namespace.external[-1][2] is not None:
            parser.error(f"--label {values}: that node has a label already ({namespace.external[-1][2]})")
        namespace.external[-1][2] = values


def external_runs(specs) -> list[ExternalNode]:
    """The external nodes of the command line, checked (ConfigError naming the problem)."""
    out: list[ExternalNode] = []
    for role, command, label in specs or []:
        opt = f"--{role}-node"
        try:
            words = shlex.split(command)
        except ValueError as exc:
            raise ConfigError(f"{opt} {command!r}: {exc}") from None
        if not words:
            raise ConfigError(f"{opt}: empty command")
        first = words[0]
        if "$" not in first and shutil.which(first) is None:
            raise ConfigError(f"{opt} {command!r}: {first!r} is not an executable file or a command on PATH")
        if label is None:
            base = f"ext_{role}"
            label, n = base, 1
            while label in [e.label for e in out]:
                n += 1
                label = f"{base}-{n}"
        if not LABEL_RE.match(label) or label in RESERVED_LABELS:
            raise ConfigError(f"--label {label!r}: a run label is 1-64 of A-Z a-z 0-9 _ . + - (not starting with "
                              f". + -) and not one of {sorted(RESERVED_LABELS)}")
        if label in [e.label for e in out]:
            raise ConfigError(f"--label {label!r} is given twice")
        out.append(ExternalNode(role=role, command=command, label=label))
    return out


def check_run_values(args) -> None:
    """--seed, --duration and --timeout against the schema's ranges (the nodes would refuse them)."""
    if args.seed is not None:
        check_value(SCHEMA_BY_NAME[COMMON]["seed"], args.seed, "--seed: ")
    if args.duration is not None:
        check_value(SCHEMA_BY_NAME[COMMON]["duration"], args.duration, "--duration: ")
    if args.timeout is not None:
        check_value(SCHEMA_BY_NAME["plant"]["command_timeout"], args.timeout, "--timeout: ")


def controller_plan(args, cfg, externals) -> list[tuple[str, str, str]]:
    """(label, built-in mode, plugin) of every built-in or plugin run: --controller, else the
    parameter file's controller.plugin, else ft_do (none when only external nodes are given)."""
    spec = args.controller
    if spec is None and cfg.controller.mode not in MODES:
        spec = cfg.controller.mode             # the parameter file's controller.plugin
        where = f"{cfg.source}: parameter 'controller.plugin'"
    else:
        where = "--controller"
        spec = spec or ("ft_do" if not externals else None)
    if spec is None:
        return []
    if spec == "all":                           # the paper's three (heli_ft_control.control.laws.PAPER)
        return [(m, m, "") for m in PAPER]
    if spec in MODES:
        return [(spec, spec, "")]
    try:
        label = check_controller(spec)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    if label in RESERVED_LABELS or label in [e.label for e in externals]:
        raise ConfigError(f"{where}: the plugin's name {label!r} is taken (a built-in law, a folder or a --label)")
    return [(label, "ft_do", spec)]


def node_commands(items: list[str]) -> dict[str, list[str]]:
    """--node-command NODE=COMMAND items as {node: argv}; ConfigError naming a bad one."""
    out = {}
    for item in items:
        name, sep, cmd = item.partition("=")
        if not sep or name not in NODES or not cmd.strip():
            raise ConfigError(f"--node-command expects NODE=COMMAND with NODE one of {', '.join(NODES)}, got {item!r}")
        try:
            words = shlex.split(cmd)
        except ValueError as exc:
            raise ConfigError(f"--node-command {item!r}: {exc}") from None
        if "$" not in words[0] and shutil.which(words[0]) is None:
            raise ConfigError(f"--node-command {item!r}: {words[0]!r} is not an executable file or a command on PATH")
        out[name] = words
    return out


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="sil", description="Run the heli_ft_control ROS 2 graph (plant, reference, "
                                 "observer, controller, recorder) and compare the controllers from the bags.")
    ap.add_argument("--controller", default=None, metavar="{" + ",".join(list(MODES) + ["all"]) + ",pkg.module:Class}",
                    help="built-in controller(s) or a controller plugin class to run, labelled by its name (default: "
                         "the parameter file's controller.plugin if set, else ft_do, or none when an external node "
                         "is given)")
    ap.add_argument("--seed", type=int, default=None, help="run seed (default: the config's)")
    ap.add_argument("--config", default=None, help="ROS 2 parameter YAML (default: config/scenario.yaml)")
    ap.add_argument("--scenario", default=None, metavar="NAME",
                    help="fly a scenario (a name under scenarios/ or a scenario file; docs/SCENARIOS.md): its "
                         "parameters over its base file become the run's parameter file")
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the config's)")
    ap.add_argument("--out", default="bags", help="output folder (default: bags)")
    ap.add_argument("--realtime", action="store_true", help="pace the plant by the wall clock")
    ap.add_argument("--rt-priority", type=int, default=0, metavar="N",
                    help="run plant, observer, controller and reference under a real-time policy at priority N (1..99; needs "
                         "root or CAP_SYS_NICE; default 0: the normal scheduler; docs/GRAPH.md, \"Real-time runs\")")
    ap.add_argument("--rt-policy", choices=["fifo", "rr"], default="fifo",
                    help="the policy of --rt-priority: SCHED_FIFO (default) or SCHED_RR")
    ap.add_argument("--cpus", default="", metavar="LIST",
                    help="pin plant, observer, controller and reference to these CPUs, e.g. '1' or '0-1' (default: any)")
    ap.add_argument("--timeout", type=float, default=None, help="wall seconds the plant waits for a command")
    ap.add_argument("--progress", choices=["auto", "always", "never"], default="auto",
                    help="progress bar on stderr (auto: when stderr is a terminal)")
    ap.add_argument("--controller-node", dest="external", action=_External, metavar="COMMAND",
                    help="one more run with this process in place of the built-in controller (docs/CONTRACT.md); "
                         "one string, split like a shell, $HELI_PARAMS_FILE etc. expanded; no ROS arguments added")
    ap.add_argument("--observer-node", dest="external", action=_External, metavar="COMMAND",
                    help="one more run with this process in place of the built-in observer (controller: ft_do)")
    ap.add_argument("--label", action=_Label, metavar="NAME",
                    help="name of the run of the --controller-node/--observer-node given just before "
                         "(default ext_controller, ext_observer)")
    ap.add_argument("--node-command", action="append", default=[], metavar="NODE=COMMAND",
                    help="start NODE with COMMAND instead of its executable (e.g. on another host: "
                         "'controller=ssh -tt companion controller'); '--ros-args --params-file <run params>' "
                         "is appended; repeatable")
    add_foxglove_args(ap)
    return ap


# --- live view (sil --foxglove): the bridge runs as an extra process on each graph's domain ---
FOXGLOVE_PORT = 8765


def add_foxglove_args(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--foxglove", nargs="?", type=int, const=FOXGLOVE_PORT, default=None, metavar="PORT",
                    help=f"stream the graph live to Foxglove on ws://HOST:PORT (default port {FOXGLOVE_PORT})")
    ap.add_argument("--foxglove-host", default="127.0.0.1", metavar="HOST",
                    help="address the live view binds (default 127.0.0.1: this machine only)")


def check_foxglove(args) -> None:
    """ConfigError unless --foxglove's port is valid and free on --foxglove-host."""
    if args.foxglove is None:
        return
    if not 1 <= args.foxglove <= 65535:
        raise ConfigError(f"--foxglove port must be in 1..65535, got {args.foxglove}")
    s = socket.socket(socket.AF_INET6 if ":" in args.foxglove_host else socket.AF_INET, socket.SOCK_STREAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        s.bind((args.foxglove_host, args.foxglove))
    except OSError as exc:
        raise ConfigError(f"--foxglove: cannot serve on {args.foxglove_host}:{args.foxglove}: {exc.strerror or exc}")
    finally:
        s.close()


def main(argv: list[str] | None = None) -> int:
    from heli_ft_control.ros.shutdown import finish
    return finish(_main(argv))      # after DDS was used: exit now, skipping finalization (ros/shutdown.py)


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        cfg_path, cfg, runs, commands = check_args(args)
    except ConfigError as exc:
        print(f"sil: error: {exc}", file=sys.stderr)
        return 2
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    dds_defaults(os.environ)            # for the status watcher in this process
    seed = args.seed if args.seed is not None else cfg.seed
    batch = batch_folder(Path(args.out).resolve(), seed)
    try:
        make_batch(batch)
    except OSError as exc:
        print(f"sil: error: --out {args.out}: cannot create the batch folder {batch}: {exc.strerror or exc}",
              file=sys.stderr)
        return 2
    with stop_requests() as interrupted:
        flown = fly(args, cfg_path, runs, commands, batch, seed, interrupted)
    return report(flown, seed, batch, interrupted)


def check_args(args) -> tuple[Path, RunConfig, list, dict[str, list[str]]]:
    """The parameter file, its RunConfig, the runs (label, built-in mode, plugin, external node;
    built-in ones first) and the --node-command commands; ConfigError naming a bad argument."""
    cfg_path = Path(args.config).resolve() if args.config else default_config_path()
    if args.scenario is not None:
        if args.config:
            raise ConfigError("--scenario and --config exclude each other (a scenario names its base file)")
        cfg_path = scenario_params(args.scenario, Path(args.out))
    cfg = load_run_config(cfg_path)
    if args.controller is not None and args.controller not in list(MODES) + ["all"] and ":" not in args.controller:
        raise ConfigError(f"--controller {args.controller!r} is not one of {list(MODES) + ['all']} nor a plugin "
                          "'pkg.module:Class'")
    check_run_values(args)
    if args.duration is not None:
        n = args.duration / cfg.control_period
        if abs(n - round(n)) > 1e-6:
            raise ConfigError(f"--duration {args.duration} must be a positive multiple of the control period "
                              f"{cfg.control_period} s")
    externals = external_runs(args.external)
    runs = controller_plan(args, cfg, externals)
    commands = node_commands(args.node_command)
    check_foxglove(args)
    if not 0 <= args.rt_priority <= 99:
        raise ConfigError(f"--rt-priority must be in 0..99 (0 = the normal scheduler), got {args.rt_priority}")
    if args.rt_priority and not os.sched_get_priority_min(os.SCHED_FIFO) <= args.rt_priority:
        raise ConfigError(f"--rt-priority {args.rt_priority}: below the minimum real-time priority")
    if args.cpus:
        parse_cpus(args.cpus)
    out_root = Path(args.out).resolve()
    if out_root.exists() and not out_root.is_dir():
        raise ConfigError(f"--out {args.out} is a file, not a folder")
    plan = [(label, m, plugin, None) for label, m, plugin in runs] + [(e.label, "ft_do", "", e) for e in externals]
    return cfg_path, cfg, plan, commands


def plan_of(args, cfg_path: Path, batch: Path, run: tuple, commands: dict[str, list[str]]) -> RunPlan:
    """The plan of one run of the batch; with --foxglove, the bridge and the recorder's live feed."""
    label, mode, plugin, ext = run
    plan = plan_run(mode, args, cfg_path, batch, batch / "logs" / label, label if (ext or plugin) else None, plugin)
    plan.external, plan.commands = ext, commands
    if args.foxglove is not None:
        plan.live_feed = live_feed_path()
        plan.peers = ("foxglove_bridge",)       # so the view sees every step
        plan.extra = {"foxglove_bridge": executable("foxglove_bridge") + [
            "--port", str(args.foxglove), "--host", args.foxglove_host, "--feed", plan.live_feed]}
    return plan


def fly(args, cfg_path: Path, runs: list, commands: dict[str, list[str]], batch: Path, seed: int,
        interrupted: list) -> list[Flown]:
    """Fly the runs one after the other, each on a fresh domain, until done or interrupted."""
    flown = []
    domains = Domains()
    try:
        for run in runs:
            domain = domains.next()
            env = graph_environment(domain)
            print(f"sil: {run[0]}: seed {seed}, ROS_DOMAIN_ID {domain}, "
                  f"discovery {env['ROS_AUTOMATIC_DISCOVERY_RANGE']}, bag {batch / run[0]}", flush=True)
            plan = plan_of(args, cfg_path, batch, run, commands)
            oc = fly_one(args, plan, env, domain, interrupted)
            for line in oc.report():
                print(f"sil: {plan.label}: {line}", flush=True)
            bag, note = recover_unclosed(oc.folder)
            if note:
                print(f"sil: {plan.label}: {note}", flush=True)
            flown.append(Flown(plan, oc, bag))
            if interrupted:
                break
    finally:
        domains.release()
    return flown


def fly_one(args, plan: RunPlan, env: dict[str, str], domain: int, interrupted: list) -> RunOutcome:
    """One run on the launcher (run_graph), with its progress bar and what the user should know first."""
    label, ext = plan.label, plan.external
    if ext is not None:
        print(f"sil: {label}: external {ext.role}: {ext.command} (log {plan.logs / (ext.role + '.log')}; "
              f"HELI_PARAMS_FILE={plan.params})", flush=True)
    progress = Progress(args.progress, label, plan.config().duration)
    if args.foxglove is not None:
        print(f"sil: {label}: live view on ws://{args.foxglove_host}:{args.foxglove} "
              "(Foxglove: Open connection; layout foxglove/heli_ft_control.json)", flush=True)
    try:
        return run_graph(plan, env, domain, interrupted, progress.update)
    finally:
        progress.close()


def report(flown: list, seed: int, batch: Path, interrupted: list) -> int:
    """The bag checks, the timing reports and the comparison table; the exit status."""
    runs, bag_errors, notes = read_bags(flown)
    for e in notes:
        print(f"sil: {e}", file=sys.stderr)
    for e in bag_errors:
        print(f"sil: bag check failed: {e}", file=sys.stderr)
    for run in runs:
        if run.timing is not None:      # a real-time run's timing report (docs/GRAPH.md, "Real-time runs")
            print(f"sil: {run_label(run)}: timing: {format_timing(run.timing)}", flush=True)
    if runs:
        comp = comparison(runs)
        files = write_tables(comp, batch)
        print()
        print(f"Comparison from the bags (seed {seed}; the helicopter parameters are the project's representative "
              "values, not the paper's lost Table 1):")
        print(console_table(comp))
        print(f"\ntables: {', '.join(str(f) for f in files)}")
    if interrupted:
        print("sil: interrupted; the bags written so far are closed and readable", file=sys.stderr)
        return 130
    failed = [oc for oc in (f.outcome for f in flown) if oc.status != "finished" or oc.node_errors]
    if failed or bag_errors:
        for oc in failed:
            print(f"sil: FAILED {oc.mode}: {oc.message}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
