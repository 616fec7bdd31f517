"""The timing report of a real-time run, from its /heli/timing messages (StepTiming). No ROS.

In a real-time run (plant parameter ``realtime``) the plant publishes, per step k, when the
command of step k arrived against its deadline (docs/GRAPH.md, "Real-time runs"). This
module turns those messages into the report that the bag reader, ``sil`` and ``evaluate``
show: late, missing and rejected commands, the command latency (p50, p99, max and a
histogram in fractions of the control period) and the plant's own step jitter (how late
state_k went out against its nominal time), with the run's timing judgement: the plant's
own (the final RunStatus's cause TIMING) beside the threshold of the bag's parameters.
"""
from __future__ import annotations

import math

import numpy as np

# StepTiming.outcome (msg_defs/msg/StepTiming.msg)
ON_TIME, LATE, MISSING, REJECTED = 0, 1, 2, 3
# upper edges of the latency histogram, in control periods (the last bin: beyond one period)
HIST_EDGES = (0.25, 0.5, 1.0, 2.0)


def _pcts(values: np.ndarray) -> dict[str, float]:
    """p50, p99 and max [ms] of ``values`` [s] (NaN without values)."""
    if len(values) == 0:
        return {"p50_ms": math.nan, "p99_ms": math.nan, "max_ms": math.nan}
    p50, p99 = np.percentile(values, [50, 99])
    return {"p50_ms": float(p50) * 1e3, "p99_ms": float(p99) * 1e3, "max_ms": float(np.max(values)) * 1e3}


def histogram(latency: np.ndarray, dt: float) -> dict[str, int]:
    """Counts of arrived commands by latency, in fractions of the control period ``dt``."""
    edges = [0.0] + [e * dt for e in HIST_EDGES] + [math.inf]
    counts, _ = np.histogram(latency, bins=edges)
    names = [f"<={e:g}T" for e in HIST_EDGES] + [f">{HIST_EDGES[-1]:g}T"]
    return {n: int(c) for n, c in zip(names, counts)}


def timing_report(msgs: list[dict], dt: float, max_late_fraction: float, judged_invalid: bool | None = None) -> dict:
    """The report of one run's StepTiming messages (flat dicts: step, outcome, latency, budget,
    release_delay). ``judged_invalid``: the plant's own verdict (its final status has cause
    TIMING), None if the bag holds no final status."""
    outcome = np.array([int(m["outcome"]) for m in msgs], dtype=np.int64)
    latency = np.array([float(m["latency"]) for m in msgs], dtype=float)
    release = np.array([float(m["release_delay"]) for m in msgs], dtype=float)
    steps = len(msgs)
    late, missing, rejected = (int(np.sum(outcome == c)) for c in (LATE, MISSING, REJECTED))
    arrived = latency[np.isfinite(latency)]
    frac = (late + missing) / steps if steps else 0.0
    by_threshold = frac > max_late_fraction
    rep = {
        "steps": steps, "on_time": int(np.sum(outcome == ON_TIME)), "late": late, "missing": missing,
        "rejected": rejected, "late_fraction": frac, "max_late_fraction": max_late_fraction,
        "latency": _pcts(arrived), "latency_histogram": histogram(arrived, dt), "step_jitter": _pcts(release),
        "control_period": dt,
        "invalid_by_threshold": bool(by_threshold),
        "judged_invalid": judged_invalid,
        "status": "timing-invalid" if (judged_invalid if judged_invalid is not None else by_threshold) else "timing-ok",
    }
    return rep


def _ms(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{v:.2f}"


def format_timing(rep: dict) -> str:
    """One line: 'timing-ok: 2000 steps, late 3, missing 0, ...'."""
    lat, jit = rep["latency"], rep["step_jitter"]
    hist = ", ".join(f"{k} {v}" for k, v in rep["latency_histogram"].items())
    return (f"{rep['status']}: {rep['steps']} steps, late {rep['late']}, missing {rep['missing']}, "
            f"rejected {rep['rejected']} ({100 * rep['late_fraction']:.2f} % late or missing; allowed "
            f"{100 * rep['max_late_fraction']:g} %); command latency p50 {_ms(lat['p50_ms'])} ms, p99 "
            f"{_ms(lat['p99_ms'])} ms, max {_ms(lat['max_ms'])} ms (T = {1e3 * rep['control_period']:g} ms: {hist}); "
            f"plant step jitter p50 {_ms(jit['p50_ms'])} ms, p99 {_ms(jit['p99_ms'])} ms, max {_ms(jit['max_ms'])} ms")


def max_late_fraction_of(meta: dict[str, str]) -> float:
    """The plant's realtime_max_late_fraction in the bag's embedded parameter file (else the default)."""
    from heli_ft_control.schema import SCHEMA_BY_NAME
    default = float(SCHEMA_BY_NAME["plant"]["realtime_max_late_fraction"].default)
    try:
        import yaml
        doc = yaml.safe_load(meta.get("config_yaml", "")) or {}
        value = ((doc.get("plant") or doc.get("/plant") or {}).get("ros__parameters") or {}).get(
            "realtime_max_late_fraction")
        return float(value) if value is not None else default
    except Exception:  # noqa: BLE001 - no PyYAML or an unreadable file: the default
        return default
