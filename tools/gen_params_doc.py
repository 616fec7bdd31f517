"""Write docs/PARAMETERS.md from the parameter schema (python tools/gen_params_doc.py)."""
from __future__ import annotations

from pathlib import Path

from heli_ft_control.schema import SCHEMA

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    lines = ["# Parameters", "",
             "Generated from `heli_ft_control/schema.py` (`SCHEMA`) by `tools/gen_params_doc.py`; do not edit by hand.",
             "", "Every runner reads one ROS 2 parameter file (`config/scenario.yaml` by default): `simulate` and "
             "`sil` in process, every node through `--ros-args --params-file`. Parameters under `/**` are "
             "declared by every node; the others by the node named. Nested names (`wind.mean`) are nested maps "
             "in YAML. An unknown name, a wrong type or a value out of range stops the runner or node before it "
             "starts, with the parameter named. Nodes declare each parameter read-only with a descriptor "
             "(description with unit, range).", ""]
    for section, params in SCHEMA.items():
        lines += [f"## `{section}`", "", "| parameter | default | unit | range / choices | meaning |", "|---|---|---|---|---|"]
        for p in params:
            rng = (", ".join(p.choices) if p.choices else f"[{p.lo:g}, {p.hi:g}]" if p.lo is not None else "")
            lines.append(f"| `{p.name}` | `{p.default}` | {p.unit} | {rng} | {p.description} |")
        lines.append("")
    (ROOT / "docs" / "PARAMETERS.md").write_text("\n".join(lines))


if __name__ == "__main__":
    main()
