"""``benchmark``: score controllers on every scenario of a suite against the built-in baselines.

Built on the study machinery (heli_ft_control.study): a benchmark is a ``Study``
whose cells are the suite's scenarios and whose controllers are the named ones plus the
built-in baselines (ft_do, ft, bs); ``run_study`` executes it (locally in --jobs processes
or on a Dask scheduler, resumable, one tidy row per run in runs/), ``write_tables`` writes
runs.parquet / runs.csv, and ``scorecard`` turns the rows into scorecard.md, scorecard.json
and scorecard.png (docs/BENCHMARK.md).

A controller is named as
- a built-in law: ``ft_do``, ``ft``, ``bs`` (or any registered name);
- a plugin ``pkg.module:Class`` (heli_ft_control.control.plugins);
- a parameter file (``*.yaml``, e.g. from ``tune``): its ``controller`` and ``observer``
  sections (gains, mode or plugin) replace the scenario's; the label is the file's stem.

Per scenario and controller, over the seeds: the median of ITAE on ||e|| (``norm_itae``),
max ||e|| (``norm_max_abs``), peak attitude (max |roll|, |pitch|), peak body rate, effort
(sum of the four channels' RMS-type effort, metrics.control_effort), time in saturation
((command-clipped + actuator-saturated steps) x control period), and the failures
(diverged runs) counted; each metric against each baseline as the paired per-seed ratio
(median, percentile-bootstrap CI, Wilcoxon p; heli_ft_control.study.stats.paired) over
the seeds where both finished.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import yaml

from heli_ft_control.config import run_config_from_sections
from heli_ft_control.errors import ConfigError
from heli_ft_control.metrics import CHANNELS, CHATTER_CUTOFF, CONTROLLERS, SETTLE_BAND
from heli_ft_control.param_files import default_config_path, read_param_file
from heli_ft_control.scenarios import Suite, load_suite
from heli_ft_control.schema import COMMON
from heli_ft_control.study.params import apply_overrides, check_override
from heli_ft_control.study.parse import parse_seed_set
from heli_ft_control.study.spec import Point, Study
from heli_ft_control.study.stats import paired

BASELINES = CONTROLLERS             # ft_do, ft, bs
SEED_SETS = {"smoke": "0:5", "tuning": "0:100", "heldout": "100:200"}
# scorecard metric -> (label, how a row gives it)
METRICS = {
    "norm_itae": "ITAE ‖e‖ [m s^2]",
    "norm_max_abs": "max ‖e‖ [m]",
    "peak_attitude": "peak attitude [deg]",
    "peak_body_rate": "peak body rate [deg/s]",
    "effort": "effort [rad² s]",
    "saturation_time": "time in saturation [s]",
}


class ControllerSpec:
    """One named controller: its label, the mode run() gets, and the sections it replaces."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.sections: dict[str, dict[str, Any]] = {}
        self.overrides: dict[str, Any] = {}        # dotted name -> value (a tuned file's parameters)
        if name.endswith((".yaml", ".yml")) and _is_tune_result(Path(name)):
            # a tuned file of `tune` (tuned/<law>.yaml): its law, and its parameters over each scenario's
            path = Path(name)
            doc = yaml.safe_load(path.read_text())
            if not isinstance(doc.get("law"), str) or not isinstance(doc.get("parameters"), dict):
                raise ConfigError(f"tuned file {path}: expected 'law' (a name) and 'parameters' (a mapping)")
            self.mode = doc["law"]
            self.overrides = {d: check_override(d, v, f"tuned file {path}: '{d}': ") for d, v in doc["parameters"].items()}
            self.label = path.stem
        elif name.endswith((".yaml", ".yml")):
            path = Path(name)
            sec = read_param_file(path, expand=False)
            self.sections = {k: v for k, v in sec.items() if k in ("controller", "observer")}
            if "controller" not in self.sections:
                raise ConfigError(f"controller file {path}: no 'controller' section")
            c = self.sections["controller"]
            self.mode = c.get("plugin") or c.get("mode") or "ft_do"
            self.label = path.stem
        else:
            self.mode = name
            self.label = name.rsplit(":", 1)[-1] if ":" in name else name
        from heli_ft_control.control.plugins import load_controller
        try:
            load_controller(self.mode)
        except ConfigError:
            raise
        except Exception as exc:  # noqa: BLE001 - any import or lookup failure of a user's name
            raise ConfigError(f"controller {name!r}: cannot be loaded ({exc})") from None

    def apply(self, sections: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
        out = {k: dict(v) for k, v in sections.items()}
        for sec, values in self.sections.items():
            out.setdefault(sec, {}).update(values)
        return apply_overrides(out, self.overrides) if self.overrides else out


def _is_tune_result(path: Path) -> bool:
    """Whether a controller file is a tuned file of ``tune`` (top-level ``law:``) rather than a
    ROS 2 parameter file (node sections)."""
    try:
        doc = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"controller file {path} does not exist") from None
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"controller file {path} cannot be read: {exc}") from None
    return isinstance(doc, dict) and "law" in doc        # "law" is no node section


def seed_set(value: str) -> tuple[str, list[int]]:
    """(name, seeds) of --seeds: a named set (smoke, tuning, heldout), 'A:B' or a comma list."""
    spec = SEED_SETS.get(value, value)
    if "," in spec:
        spec = [int(v) for v in spec.split(",")] if all(v.strip().isdigit() for v in spec.split(",")) else spec
    return (value if value in SEED_SETS else "seeds"), parse_seed_set(Path("--seeds"), "seeds", spec)


def build(controllers: list[str], suite: str | Path = "standard", seeds: str = "heldout",
          base: str | Path | None = None, jobs: int = 1, force: bool = False) -> tuple[Study, Suite, list[str]]:
    """The benchmark as a Study (every run planned and every configuration built) and its suite;
    returns (study, suite, the labels of the named controllers)."""
    if not controllers:
        raise ConfigError("name at least one controller")
    specs = [ControllerSpec(c) for c in controllers]
    named = [s.label for s in specs]
    if len(set(named)) != len(named):
        raise ConfigError(f"two controllers have the same label: {named}")
    for b in BASELINES:
        if b not in named:
            specs.append(ControllerSpec(b))
    st = load_suite(suite, base)
    set_name, seed_list = seed_set(seeds)
    base_path = st.base or default_config_path()
    from heli_ft_control.sim.plan import size_plan
    # the plan's size before any configuration is built (sim/plan.py; refused above its limits unless force)
    per_run = max(s.config().duration for s in st.scenarios)
    plan_line = size_plan({sp.mode: len(st.scenarios) * len(seed_list) for sp in specs}, per_run, jobs, force,
                          f"benchmark {st.name}")
    cells, cfgs = [], []
    per_cell: list[dict[str, Any]] = []
    for scn in st.scenarios:
        sec = scn.sections()
        cells.append({})
        per_cell.append({s.label: run_config_from_sections(s.apply(sec), f"scenario {scn.name} with {s.name}")
                         for s in specs})
        cfgs.append(per_cell[-1][specs[0].label])
    raw = {"benchmark": st.name, "scenarios": [s.name for s in st.scenarios], "controllers": [s.name for s in specs],
           "scenario_bases": {s.name: str(s.base) for s in st.scenarios},
           "seeds": {set_name: [seed_list[0], seed_list[-1], len(seed_list)]},
           "scenario_values": {s.name: {k: repr(v) for k, v in s.overrides.items()} for s in st.scenarios},
           "controller_sections": {s.name: s.sections for s in specs}}
    study = Study(path=st.path, raw=raw, name=f"benchmark-{st.name}", base=base_path,
                  base_text=base_path.read_text(), duration=0.0, controllers=[s.label for s in specs],
                  seed_sets={set_name: seed_list}, sweep_names=[], grid_names=[], grid_values={}, cells=cells,
                  cell_configs=cfgs, settle_band=SETTLE_BAND, chatter_cutoff=CHATTER_CUTOFF, resamples=2000,
                  bootstrap_seed=20190101, confidence=0.95, ordering_metric="mean_abs", compare=["norm_itae"],
                  primary="norm_itae", specs={s.label: s.mode for s in specs}, plan_line=plan_line)
    for ci, scn in enumerate(st.scenarios):
        for seed in seed_list:
            for s in specs:
                ident = (("cell", ci), ("scenario", scn.name), ("seed_set", set_name), ("seed", seed),
                         ("controller", s.label))
                study.points.append(Point(key=f"{scn.name}_s{seed}_{_safe(s.label)}", cell=ci, seed_set=set_name,
                                          seed=seed, controller=s.label, cfg=per_cell[ci][s.label].with_seed(seed),
                                          ident=ident, settle_band=SETTLE_BAND, chatter_cutoff=CHATTER_CUTOFF,
                                          spec=s.mode))
    return study, st, named


def _safe(label: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in label)


def metric_value(row: dict, metric: str, dt: float) -> float:
    if metric == "effort":
        return float(sum(row[f"{ch}_effort"] for ch in CHANNELS))
    if metric == "saturation_time":
        return float((row["command_clipped_steps"] + row["actuator_saturated_steps"]) * dt)
    return float(row[metric])


def scorecard(study: Study, suite: Suite, rows: list[dict], named: list[str]) -> dict:
    """The scorecard document: per scenario, per controller the medians, failures and paired ratios."""
    dt = {ci: cfg.control_period for ci, cfg in enumerate(study.cell_configs)}
    doc: dict[str, Any] = {"suite": suite.name, "controllers": named, "baselines": list(BASELINES),
                           "seeds": {k: [v[0], v[-1], len(v)] for k, v in study.seed_sets.items()},
                           "confidence": study.confidence, "metrics": METRICS, "scenarios": []}
    for ci, scn in enumerate(suite.scenarios):
        cell = [r for r in rows if r["cell"] == ci]
        entry: dict[str, Any] = {"name": scn.name, "description": scn.description,
                                 "rationale": suite.rationale.get(scn.name, ""), "controllers": {}}
        values: dict[str, dict[str, dict[int, float]]] = {}
        for label in study.controllers:
            mine = [r for r in cell if r["controller"] == label]
            ok = [r for r in mine if not r["diverged"]]
            values[label] = {m: {r["seed"]: metric_value(r, m, dt[ci]) for r in ok} for m in METRICS}
            med = {}
            for m in METRICS:
                v = sorted(x for x in values[label][m].values() if math.isfinite(x))
                med[m] = (v[len(v) // 2] if len(v) % 2 else 0.5 * (v[len(v) // 2 - 1] + v[len(v) // 2])) if v \
                    else float("nan")
            entry["controllers"][label] = {"runs": len(mine), "failures": len(mine) - len(ok), "median": med}
        for label in study.controllers:
            vs = {}
            for b in BASELINES:
                if b == label:
                    continue
                vs[b] = {m: paired(values[label][m], values[b][m], study.resamples, study.bootstrap_seed,
                                   study.confidence) for m in METRICS}
            entry["controllers"][label]["vs"] = vs
        doc["scenarios"].append(entry)
    return doc


def _fmt(x: float, digits: int = 3) -> str:
    if x is None or not math.isfinite(x):
        return "–"
    return f"{x:.{digits}g}"


def markdown(doc: dict, command: str, wall: float) -> str:
    pct = int(round(doc["confidence"] * 100))
    lines = [f"# Scorecard: suite `{doc['suite']}`", "",
             f"Made by `{command}` ({wall:.0f} s of wall time for the runs). Seeds: "
             + ", ".join(f"{k} {v[0]}–{v[1]} ({v[2]})" for k, v in doc["seeds"].items())
             + f". Medians over the seeds each controller finished; failures are diverged runs. "
             f"Ratios: the paired per-seed ratio controller / baseline of ITAE on ‖e‖ (median [{pct} % bootstrap CI]; "
             "< 1: better than the baseline), over the seeds both finished. Every metric against every baseline, "
             "with Wilcoxon p-values: scorecard.json.", ""]
    for sc in doc["scenarios"]:
        lines += [f"## {sc['name']}", "", f"{sc['description']}. *Why:* {sc['rationale']}", ""]
        head = ["controller", "failures"] + [METRICS[m] for m in METRICS]
        head += [f"ITAE / {b}" for b in doc["baselines"]]
        lines.append("| " + " | ".join(head) + " |")
        lines.append("|" + "---|" * len(head))
        for label, c in sc["controllers"].items():
            cells = [f"**{label}**" if label in doc["controllers"] else label, f"{c['failures']}/{c['runs']}"]
            cells += [_fmt(c["median"][m]) for m in METRICS]
            for b in doc["baselines"]:
                if b == label:
                    cells.append("1")
                    continue
                p = c["vs"][b]["norm_itae"]
                cells.append(f"{_fmt(p['median_ratio'])} [{_fmt(p['ci_low'])}, {_fmt(p['ci_high'])}]" if p["n"]
                             else "–")
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines) + "\n"


def figure(doc: dict, path: Path) -> Path:
    """One summary figure: median ITAE on ||e|| per scenario and controller (log scale), failures marked."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    scen = [s["name"] for s in doc["scenarios"]]
    labels = list(doc["scenarios"][0]["controllers"])
    fig, ax = plt.subplots(figsize=(max(8.0, 0.7 * len(scen) * len(labels) / 2), 4.8), dpi=110)
    w = 0.8 / len(labels)
    x = np.arange(len(scen))
    for j, lab in enumerate(labels):
        vals = [s["controllers"][lab]["median"]["norm_itae"] for s in doc["scenarios"]]
        ax.bar(x + (j - (len(labels) - 1) / 2) * w, vals, w, label=lab)
        for i, s in enumerate(doc["scenarios"]):
            f = s["controllers"][lab]["failures"]
            if f:
                ax.annotate(f"{f}✕", (x[i] + (j - (len(labels) - 1) / 2) * w, max(vals[i], 1e-3) if
                                      math.isfinite(vals[i]) else 1e-3), ha="center", va="bottom", fontsize=7)
    ax.set_yscale("log")
    ax.set_xticks(x, scen, rotation=35, ha="right", fontsize=8)
    ax.set_ylabel("median ITAE on ||e|| [m s²]")
    ax.set_title(f"suite {doc['suite']}: median ITAE per scenario (n✕: diverged runs)")
    ax.legend(fontsize=8)
    ax.grid(axis="y", which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def write_scorecard(doc: dict, out: Path, command: str, wall: float, figures: bool = True) -> list[Path]:
    out = Path(out)
    doc = dict(doc, command=command, wall_time_s=wall)
    (out / "scorecard.json").write_text(json.dumps(doc, indent=1, allow_nan=True))
    (out / "scorecard.md").write_text(markdown(doc, command, wall))
    files = [out / "scorecard.json", out / "scorecard.md"]
    if figures:
        files.append(figure(doc, out / "scorecard.png"))
    return files


__all__ = ["BASELINES", "COMMON", "METRICS", "SEED_SETS", "build", "scorecard", "write_scorecard"]
