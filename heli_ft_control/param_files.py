"""Parameter files: ROS 2 parameter YAML (``node: ros__parameters:``) read, checked for
structure, merged over the airframe file they name, and written.

The same file feeds ``simulate`` (in process) and the ROS nodes (``--params-file``).
Parameters common to every node sit under ``/**``; node-specific ones under the node's
name. The values are checked against the schema (heli_ft_control.schema) when a run's
configuration is built from them (heli_ft_control.config).
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from heli_ft_control.errors import ConfigError
from heli_ft_control.schema import AIRFRAME, COMMON
from heli_ft_control.topics import NODES


def _flatten(d: dict, prefix: str = "") -> dict[str, Any]:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def airframe_path(value: str, base: Path | None = None) -> Path:
    """The parameter file of an airframe: a name under config/airframes/, or a path
    (relative to ``base``, the folder of the file naming it, then to the working directory)."""
    if value and "/" not in value and not value.endswith((".yaml", ".yml")):
        folder = default_config_path("scenario.yaml").parent / "airframes"
        path = folder / f"{value}.yaml"
        if not path.is_file():
            known = sorted(p.stem for p in folder.glob("*.yaml"))
            raise ConfigError(f"parameter '{AIRFRAME}': no airframe '{value}' (known: {', '.join(known)})")
        return path
    path = Path(value)
    if not path.is_absolute() and base is not None and (base / path).is_file():
        path = base / path
    if not path.is_file():
        raise ConfigError(f"parameter '{AIRFRAME}': airframe file {value} does not exist")
    return path


def expand_airframe(sections: dict[str, dict[str, Any]], base: Path | None = None,
                    seen: tuple[Path, ...] = ()) -> dict[str, dict[str, Any]]:
    """``sections`` over the airframe file it names (``plant.airframe`` in ``/**``): the
    airframe's values are defaults, the sections' own values win; the name stays recorded."""
    value = sections.get(COMMON, {}).get(AIRFRAME, "")
    if not value:
        return sections
    if not isinstance(value, str):
        raise ConfigError(f"parameter '{AIRFRAME}': expected a string, got {value!r}")
    path = airframe_path(value, base).resolve()
    if path in seen:
        return sections
    frame = expand_airframe(read_param_file(path, expand=False), path.parent, seen + (path,))
    merged = {k: dict(v) for k, v in frame.items()}
    for section, values in sections.items():
        merged.setdefault(section, {}).update(values)
    return merged


def read_text(path: str | Path, what: str) -> str:
    """The text of a UTF-8 file; ConfigError naming ``what`` and the path if it is missing, a
    directory, unreadable or not UTF-8 text."""
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{what} {path} does not exist") from None
    except IsADirectoryError:
        raise ConfigError(f"{what} {path} is a directory, not a file") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{what} {path} is not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    except OSError as exc:
        raise ConfigError(f"{what} {path} cannot be read: {exc.strerror or exc}") from None


# A plain scalar such as 1e9 or -2.5E-3 is a float for rcl's parameter parser (it tries
# strtod) but a string for YAML 1.1 (which wants a dot): read it as the nodes do.
FLOAT_EXP = re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$")


class ParamLoader(yaml.SafeLoader):
    """yaml.SafeLoader that also reads exponent floats without a dot (``1e9``) as numbers."""


ParamLoader.add_implicit_resolver("tag:yaml.org,2002:float", FLOAT_EXP, list("-+0123456789"))


class _ParamDumper(yaml.SafeDumper):
    """Quotes every string that rcl would read as a number or a boolean (a run label "nan",
    "inf" or "1e3" must reach the node as a string)."""


def _looks_typed(text: str) -> bool:
    if text.strip().lower() in ("true", "false", "yes", "no", "on", "off", "null", "~", ""):
        return True
    try:
        float(text)
        return True
    except ValueError:
        return False


def _represent_str(dumper: yaml.SafeDumper, value: str):
    style = '"' if _looks_typed(value) else None
    return dumper.represent_scalar("tag:yaml.org,2002:str", value, style=style)


_ParamDumper.add_representer(str, _represent_str)


def read_param_file(path: str | Path, expand: bool = True) -> dict[str, dict[str, Any]]:
    """Parse a ROS 2 parameter YAML into {section: {flat name: value}}; check structure.

    With ``expand`` the airframe the file names (``plant.airframe``) is merged in underneath.
    A file without any parameter, or with a section whose ``ros__parameters`` is empty (a
    file cut off after that line), is refused; parameters a file does not set take the
    schema defaults (docs/PARAMETERS.md), not those of config/scenario.yaml."""
    path = Path(path)
    text = read_text(path, "parameter file")
    try:
        doc = yaml.load(text, Loader=ParamLoader)
    except yaml.YAMLError as exc:
        raise ConfigError(f"parameter file {path} is not valid YAML: {' '.join(str(exc).split())}") from None
    if doc is None:
        raise ConfigError(f"parameter file {path} is empty (no parameters at all)")
    if not isinstance(doc, dict):
        raise ConfigError(f"parameter file {path}: expected a mapping of node names")
    sections: dict[str, dict[str, Any]] = {}
    for node, body in doc.items():
        key = str(node).lstrip("/") if str(node) != COMMON else COMMON
        if key not in NODES and key != COMMON:
            raise ConfigError(f"parameter file {path}: unknown node section '{node}' (known: {COMMON}, {', '.join(NODES)})")
        if not isinstance(body, dict) or set(body) != {"ros__parameters"}:
            raise ConfigError(f"parameter file {path}: section '{node}' must hold exactly 'ros__parameters'")
        params = body["ros__parameters"]
        if params is None or params == {}:
            raise ConfigError(f"parameter file {path}: '{node}.ros__parameters' is empty (is the file cut off?)")
        if not isinstance(params, dict):
            raise ConfigError(f"parameter file {path}: '{node}.ros__parameters' must be a mapping")
        for name, value in _flatten(params).items():
            if value is None:
                raise ConfigError(f"parameter file {path}: parameter '{node}.{name}' has no value")
        sections[key] = _flatten(params)
    if expand:
        sections = expand_airframe(sections, path.resolve().parent, (path.resolve(),))
    return sections


def _nest(flat: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, value in flat.items():
        d = out
        *parents, leaf = name.split(".")
        for part in parents:
            d = d.setdefault(part, {})
        d[leaf] = value
    return out


def write_param_file(sections: dict[str, dict[str, Any]], overrides: dict[str, dict[str, Any]], path: str | Path) -> None:
    """Write a ROS 2 parameter YAML: ``sections`` (as read_param_file returns) updated by ``overrides``."""
    merged = {k: dict(v) for k, v in sections.items()}
    for section, values in overrides.items():
        merged.setdefault(section, {}).update(values)
    doc = {section: {"ros__parameters": _nest(values)} for section, values in merged.items()}
    Path(path).write_text(yaml.dump(doc, Dumper=_ParamDumper, sort_keys=False, default_flow_style=None))


def default_config_path(name: str = "scenario.yaml") -> Path:
    """config/<name> (default scenario.yaml): from the source tree, else the installed share directory."""
    here = Path(__file__).resolve().parent.parent / "config" / name
    if here.is_file():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory("heli_ft_control")) / "config" / name
    except Exception:  # noqa: BLE001 - no ament index: plain venv
        return here
