"""Tracking metrics of paper section 4, shared by ``simulate`` and ``evaluate``.

Per axis over the run, with t the sample times and e the position error samples:
mean |e|, ITAE = int t |e| dt, IAE = int |e| dt, RMS = sqrt(mean e^2), max |e|.
Integrals use the trapezoidal rule over the recorded samples.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

AXES = ("x", "y", "z")
METRICS = ("mean_abs", "itae", "iae", "rms", "max_abs")
METRIC_LABELS = {"mean_abs": "mean |e| [m]", "itae": "ITAE [m s^2]", "iae": "IAE [m s]",
                 "rms": "RMS [m]", "max_abs": "max |e| [m]"}
CONTROLLERS = ("ft_do", "ft", "bs")
CONTROLLER_LABELS = {"ft_do": "FT+DO", "ft": "FT", "bs": "BS"}

# Paper Table 2, "average error of position tracking" [m]
PAPER_TABLE2 = {
    "ft_do": {"x": 0.0186, "y": 0.0724, "z": 0.0104},
    "ft": {"x": 0.0301, "y": 0.1093, "z": 0.0165},
    "bs": {"x": 0.1009, "y": 0.2642, "z": 0.0379},
}


def _trapz(y: NDArray[np.float64], t: NDArray[np.float64]) -> float:
    if len(t) < 2:
        return 0.0
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def axis_metrics(t: NDArray[np.float64], e: NDArray[np.float64]) -> dict[str, float]:
    """The five metrics of one error signal e(t)."""
    t = np.asarray(t, dtype=float)
    a = np.abs(np.asarray(e, dtype=float))
    if a.size == 0:
        return {m: float("nan") for m in METRICS}
    return {
        "mean_abs": float(np.mean(a)),
        "itae": _trapz(t * a, t),
        "iae": _trapz(a, t),
        "rms": float(np.sqrt(np.mean(a * a))),
        "max_abs": float(np.max(a)),
    }


def tracking_metrics(t: NDArray[np.float64], position: NDArray[np.float64],
                     reference: NDArray[np.float64]) -> dict[str, dict[str, float]]:
    """{axis: metrics} for position and reference samples of shape (N, 3)."""
    err = np.asarray(position, dtype=float) - np.asarray(reference, dtype=float)
    return {ax: axis_metrics(t, err[:, i]) for i, ax in enumerate(AXES)}


def ordering_holds(per_controller: dict[str, dict[str, dict[str, float]]], metric: str = "mean_abs") -> dict[str, bool]:
    """Per axis: does FT+DO < FT < BS hold for ``metric``?"""
    out = {}
    for ax in AXES:
        try:
            a, b, c = (per_controller[k][ax][metric] for k in CONTROLLERS)
        except KeyError:
            out[ax] = False
            continue
        out[ax] = bool(a < b < c)
    return out


def format_table(per_controller: dict[str, dict[str, dict[str, float]]],
                 diverged: dict[str, str] | None = None, metrics=METRICS, paper: bool = True) -> str:
    """Paper Table 2 layout: rows controllers, per axis our metrics and the paper's mean |e|.

    ``diverged`` maps a controller to the note printed after its rows (e.g. "DIVERGED at t = ...")."""
    diverged = diverged or {}
    lines = []
    for metric in metrics:
        head = f"{METRIC_LABELS[metric]:<16}" + "".join(f"{ax.upper():>11}" for ax in AXES)
        if paper and metric == "mean_abs":
            head += "   | paper Table 2:" + "".join(f"{ax.upper():>8}" for ax in AXES)
        lines.append(head)
        for ctrl in CONTROLLERS:
            if ctrl not in per_controller:
                continue
            row = f"  {CONTROLLER_LABELS[ctrl]:<14}" + "".join(
                f"{per_controller[ctrl][ax][metric]:>11.4f}" for ax in AXES)
            if paper and metric == "mean_abs":
                row += "   |              " + "".join(f"{PAPER_TABLE2[ctrl][ax]:>8.4f}" for ax in AXES)
            if ctrl in diverged:
                row += f"   {diverged[ctrl]}"
            lines.append(row)
    return "\n".join(lines)
