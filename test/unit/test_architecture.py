"""The layers of docs/ARCHITECTURE.md, enforced on the source: every import points down.

Walks the AST of every module of heli_sim and heli_ft_control (imports inside functions
included) and checks: a module imports only modules of a lower layer or of its own
subpackage; no CLI module imports another; no module imports another module's private
names; rclpy and the message classes appear only in the ROS and CLI layers.
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from support.paths import REPO as REPO_ROOT
from support.paths import SUPPORT

REPO = REPO_ROOT

# (module prefix, layer, group). A module may import a module of a lower layer, or one of
# its own group; never a higher layer, never another group of the same layer.
LAYERS = [
    ("heli_sim", 0, "heli_sim"),
    ("heli_ft_control.errors", 0, "base0"),
    ("heli_ft_control.topics", 0, "base0"),
    ("heli_ft_control.stamps", 0, "base0"),
    ("heli_ft_control.status", 0, "base0"),
    ("heli_ft_control.control", 1, "control"),
    ("heli_ft_control.config", 2, "base2"),
    ("heli_ft_control.schema", 2, "base2"),
    ("heli_ft_control.param_files", 2, "base2"),
    ("heli_ft_control.records", 2, "base2"),
    ("heli_ft_control.metrics", 2, "base2"),
    ("heli_ft_control.scenarios", 2, "base2"),
    ("heli_ft_control.wire", 3, "wire"),
    ("heli_ft_control.live", 4, "live"),
    ("heli_ft_control.sim", 4, "sim"),
    ("heli_ft_control.bag", 4, "bag"),
    ("heli_ft_control.study", 5, "study"),
    ("heli_ft_control.ros", 5, "ros"),
    ("heli_ft_control.env", 5, "env"),
    ("heli_ft_control.analysis", 6, "analysis"),
    ("heli_ft_control.cli", 7, "cli"),
    ("heli_ft_control", 0, "base0"),          # the package __init__ (version only)
]
# The middleware and the generated message classes. (ament_index_python, a file lookup in
# the install tree, is allowed everywhere: config and message definitions use it.)
ROS_MODULES = ("rclpy", "rcl_interfaces", "std_msgs", "rosgraph_msgs", "builtin_interfaces", "heli_msgs",
               "launch", "launch_ros")
ROS_ALLOWED = ("heli_ft_control.ros", "heli_ft_control.cli")


def layer_of(module: str) -> tuple[int, str] | None:
    for prefix, layer, group in LAYERS:
        if module == prefix or module.startswith(prefix + "."):
            return layer, group
    return None


def modules() -> list[tuple[str, Path]]:
    out = []
    for pkg in ("heli_sim", "heli_ft_control"):
        for f in sorted((REPO / pkg).rglob("*.py")):
            parts = list(f.relative_to(REPO).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out.append((".".join(parts), f))
    return out


def imports(module: str, path: Path, is_pkg: bool) -> list[tuple[str, list[str], int]]:
    """(imported module, imported names, line) for every import statement of the file."""
    tree = ast.parse(path.read_text(), filename=str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.extend((a.name, [], node.lineno) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".") if is_pkg else module.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out.append((target, [a.name for a in node.names], node.lineno))
    return out


MODULES = modules()


def test_every_module_has_a_layer():
    missing = [m for m, _ in MODULES if layer_of(m) is None]
    assert not missing, f"modules outside every layer of docs/ARCHITECTURE.md: {missing}"


@pytest.mark.parametrize("module,path", MODULES, ids=[m for m, _ in MODULES])
def test_imports_point_down(module, path):
    layer, group = layer_of(module)
    problems = []
    for target, names, line in imports(module, path, path.name == "__init__.py"):
        where = f"{path.relative_to(REPO)}:{line}"
        top = target.split(".")[0]
        if top in ROS_MODULES and not module.startswith(ROS_ALLOWED):
            problems.append(f"{where}: imports {target}; ROS belongs to the ros and cli layers only")
        if top not in ("heli_sim", "heli_ft_control"):
            continue
        # "from heli_ft_control import topics" imports a module, not the package
        targets = [f"{target}.{n}" if layer_of(f"{target}.{n}") and target == "heli_ft_control" else target
                   for n in (names or [""])]
        for t, n in zip(targets, names or [""]):
            tl = layer_of(t)
            if tl is None:
                continue
            t_layer, t_group = tl
            if t_group == "cli" and group == "cli" and t.split(".")[:3] != module.split(".")[:3]:
                problems.append(f"{where}: CLI module imports another CLI module ({t})")
            elif t_group != group and t_layer >= layer:
                problems.append(f"{where}: {module} (layer {layer}, {group}) imports {t} (layer {t_layer}, "
                                f"{t_group}): imports must point down")
            if n.startswith("_") and not n.startswith("__") and t != module:
                problems.append(f"{where}: imports the private name {n} of {t}")
    assert not problems, "\n".join(problems)


# ---------------------------------------------------------------- private names, paths, exits
# Private attributes a module may reach on objects it does not define: documented APIs with a
# leading underscore, and one third-party workaround (heli_sim/jit.py says why).
PRIVATE_ALLOWED = {"os._exit", "arraymath._HAVE_BLAS"}
PATH_IN_STRING = re.compile(r"\b(?:(heli_sim|heli_ft_control)/)?((?:control|sim|bag|wire|live|study|analysis|ros|cli)"
                            r"(?:/[\w]+)*/[\w]+\.py|[\w]+\.py)\b")


def _docstrings(tree: ast.AST) -> set[int]:
    """ids of the docstring nodes of a module, its classes and functions."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                out.add(id(first.value))
    return out


def _own_private_names(tree: ast.AST) -> set[str]:
    """Private names a module defines: functions, classes, assignments and attributes it sets."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            out.add(node.name)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            out.add(node.id)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            out.add(node.attr)
    return {n for n in out if n.startswith("_")}


def _module_of_path(path: str) -> str | None:
    """The module a source path names ('wire/kernels.py', 'heli_sim/plant.py'), if it exists."""
    m = PATH_IN_STRING.fullmatch(path)
    if not m:
        return None
    pkg, rest = m.group(1), m.group(2)
    for root in ([pkg] if pkg else ["heli_ft_control", "heli_sim"]):
        f = REPO / root / rest
        if f.is_file():
            return ".".join(Path(root, rest).with_suffix("").parts)
    return None


@pytest.mark.parametrize("module,path", MODULES, ids=[m for m, _ in MODULES])
def test_no_private_attribute_of_another_module(module, path):
    """``other._name`` reaches into what another module keeps private (e.g. a signal handler)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    own = _own_private_names(tree)
    problems = []
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
                and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"))):
            text = f"{ast.unparse(node.value)}.{node.attr}"
            if node.attr not in own and text not in PRIVATE_ALLOWED:
                problems.append(f"{path.relative_to(REPO)}:{node.lineno}: reaches the private attribute {text}")
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("module,path", MODULES, ids=[m for m, _ in MODULES])
def test_no_file_path_of_an_upper_layer_in_code(module, path):
    """A string naming the source file of a higher (or sideways) layer couples the layers as an import
    would, unseen by the import check (docstrings and comments may cite files freely)."""
    layer, group = layer_of(module)
    tree = ast.parse(path.read_text(), filename=str(path))
    docs = _docstrings(tree)
    problems = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
            for m in PATH_IN_STRING.finditer(node.value):
                target = _module_of_path(m.group(0))
                tl = layer_of(target) if target else None
                if tl and tl[1] != group and tl[0] >= layer:
                    problems.append(f"{path.relative_to(REPO)}:{node.lineno}: names {m.group(0)} "
                                    f"(layer {tl[0]}, {tl[1]}) from layer {layer} ({group})")
    assert not problems, "\n".join(problems)


# Entry points that start DDS end it through ros/shutdown.py (teardown, close_bounded), never by
# calling rclpy's shutdown themselves: that is the exit that could hang (docs/GRAPH.md, "Exit and
# shutdown"). examples/ and test/byo_bad_node.py are a user's own nodes, on plain rclpy on purpose.
SHUTDOWN_OWNER = REPO / "heli_ft_control" / "ros" / "shutdown.py"
SHUTDOWN_EXEMPT = {SUPPORT / "byo_bad_node.py"}
ENTRY_SOURCES = sorted(p for d in ("heli_ft_control", "heli_sim", "tools", "benchmarks", "test")
                       for p in (REPO / d).rglob("*.py") if p != SHUTDOWN_OWNER and p not in SHUTDOWN_EXEMPT)


@pytest.mark.parametrize("path", ENTRY_SOURCES, ids=[str(p.relative_to(REPO)) for p in ENTRY_SOURCES])
def test_dds_ends_only_through_the_shared_teardown(path):
    tree = ast.parse(path.read_text(), filename=str(path))
    problems = [f"{path.relative_to(REPO)}:{node.lineno}: calls {ast.unparse(node.func)}(); use "
                "heli_ft_control.ros.shutdown.teardown (or close_bounded) instead"
                for node in ast.walk(tree)
                if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                and node.func.attr in ("shutdown", "try_shutdown")
                and ast.unparse(node.func.value).split(".")[-1] == "rclpy"]
    assert not problems, "\n".join(problems)
