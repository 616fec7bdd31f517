"""Comparison tables from run bags (shared by ``sil`` and ``evaluate``)."""
from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from heli_ft_control.bag.read import RunData
from heli_ft_control.metrics import AXES, CONTROLLER_LABELS, METRIC_LABELS, METRICS, PAPER_TABLE2, format_table, ordering_holds, tracking_metrics


def run_metrics(run: RunData) -> dict:
    return tracking_metrics(run.t, run.position, run.reference)


def run_label(run: RunData) -> str:
    return run.mode or run.path.name


def comparison(runs: list[RunData]) -> dict:
    """{label: {...}} with metrics, status and counts per run."""
    out = {}
    for run in runs:
        label = run_label(run)
        if label in out:
            label = f"{label} ({run.path.name})"
        cmd = run.series.get("/heli/actuator_cmd")
        diag = run.series.get("/heli/controller/diagnostics")
        effort = {}
        if cmd is not None and len(cmd["t"]) > 1:
            for f in ("collective", "longitudinal", "lateral", "pedal"):
                v = cmd[f]
                effort[f] = float(((v[1:] ** 2 + v[:-1] ** 2) / 2 * (cmd["t"][1:] - cmd["t"][:-1])).sum())
        out[label] = {
            "path": str(run.path), "mode": run.mode, "seed": run.seed, "status": run.status,
            "reason": run.status_reason, "end_time": float(run.t[-1]) if len(run.t) else 0.0,
            "metrics": run_metrics(run), "control_effort": effort,
            "saturated_steps": int(diag["saturated"].sum()) if diag is not None else 0,
            "guard_trips": int(diag["guard_tripped"].sum()) if diag is not None else 0,
            "rejected_commands": run.rejected_commands, "late_commands": run.late_commands,
            "messages": run.counts,
            "recovered": bool(run.recovery),      # read from an unclosed bag (recorder killed)
        }
    return out


def markdown_table(comp: dict) -> str:
    esc = {m: METRIC_LABELS[m].replace("|", "\\|") for m in METRICS}
    lines = ["| controller | status | " + " | ".join(f"{esc[m]} {ax.upper()}" for m in METRICS for ax in AXES)
             + " | paper mean X | paper mean Y | paper mean Z |",
             "|---|---|" + "---|" * (len(METRICS) * 3 + 3)]
    for label, r in comp.items():
        status = (f"diverged at t = {r['end_time']:.3f} s" if r["status"] == "diverged"
                  else r["status"] if r["status"] == "finished" else f"{r['status']} (ends at t = {r['end_time']:.3f} s)")
        if r.get("recovered"):
            status += ", recovered from an unclosed bag"
        paper = PAPER_TABLE2.get(r["mode"], {})
        lines.append(f"| {CONTROLLER_LABELS.get(r['mode'], label)} | {status} | "
                     + " | ".join(f"{r['metrics'][ax][m]:.4f}" for m in METRICS for ax in AXES)
                     + " | " + " | ".join(f"{paper[ax]:.4f}" if paper else "-" for ax in AXES) + " |")
    return "\n".join(lines) + "\n"


def csv_table(comp: dict) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["controller", "mode", "status", "end_time_s", "axis"] + list(METRICS) + ["paper_mean_abs"])
    for label, r in comp.items():
        for ax in AXES:
            w.writerow([label, r["mode"], r["status"], f"{r['end_time']:.6f}", ax]
                       + [repr(r["metrics"][ax][m]) for m in METRICS]
                       + [PAPER_TABLE2.get(r["mode"], {}).get(ax, "")])
    return buf.getvalue()


def console_table(comp: dict) -> str:
    per = {r["mode"]: r["metrics"] for r in comp.values() if r["mode"]}
    div = {r["mode"]: (f"DIVERGED at t = {r['end_time']:.3f} s ({r['reason']})" if r["status"] == "diverged"
                       else f"{r['status'].upper()}: bag ends at t = {r['end_time']:.3f} s"
                       + (f" ({r['reason']})" if r["reason"] else ""))
           for r in comp.values() if r["status"] != "finished" and r["mode"]}
    text = format_table(per, div)
    if len(per) == 3:
        holds = ordering_holds(per)
        text += "\npaper ordering FT+DO < FT < BS (mean |e|): " + ", ".join(
            f"{ax.upper()} {'holds' if holds[ax] else 'fails'}" for ax in AXES)
    return text


def write_tables(comp: dict, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "table.md", out / "table.csv", out / "table.json"]
    files[0].write_text("# Tracking comparison (from the bags)\n\nHelicopter parameters are the project's "
                        "representative values, not the paper's lost Table 1.\n\n" + markdown_table(comp))
    files[1].write_text(csv_table(comp))
    files[2].write_text(json.dumps(comp, indent=1))
    return files
