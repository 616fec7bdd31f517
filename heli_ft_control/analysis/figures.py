"""The paper's figures (Figs. 3-8) and the observer figure, drawn from runs read from bags (matplotlib, Agg)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
matplotlib.rcParams["svg.fonttype"] = "none"      # text stays text: small, fast, editable SVG
matplotlib.rcParams["path.simplify_threshold"] = 0.5
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from heli_ft_control import topics  # noqa: E402
from heli_ft_control.metrics import CONTROLLER_LABELS  # noqa: E402
from heli_ft_control.records import RunResult  # noqa: E402

COLORS = {"ft_do": "tab:red", "ft": "tab:blue", "bs": "tab:green"}


def _label(run: RunResult) -> str:
    return CONTROLLER_LABELS.get(run.mode, run.path.name if run.path is not None else run.mode)


def _color(run: RunResult, i: int):
    return COLORS.get(run.mode, f"C{i + 3}")


def _save(fig, out: Path, name: str) -> list[Path]:
    files = [out / f"{name}.png", out / f"{name}.svg"]
    fig.savefig(files[0], dpi=100)
    fig.savefig(files[1])
    plt.close(fig)
    return files


MAX_POINTS = 1500


def _every(n: int) -> int:
    """Plot stride that keeps a line under MAX_POINTS points (figures stay light as SVG)."""
    return max(1, n // MAX_POINTS)


def _per_axis(runs, out, name, title, key, labels, scale=1.0, unit="", ref=None):
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for j, ax in enumerate(axes):
        if ref is not None:
            ax.plot(runs[0].t, ref[:, j] * scale, "k--", lw=1.0, label="reference")
        for i, run in enumerate(runs):
            k = _every(len(run.t))
            ax.plot(run.t[::k], getattr(run, key)[::k, j] * scale, color=_color(run, i), lw=1.0, label=_label(run))
        ax.set_ylabel(f"{labels[j]} [{unit}]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8, ncol=4)
    axes[-1].set_xlabel("time t [s]")
    fig.suptitle(title)
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.08, top=0.92, hspace=0.25, wspace=0.3)
    return _save(fig, out, name)


FIGURES = ("fig3_wind", "fig4_position", "fig5_velocity", "fig6_attitude", "fig7_rates", "fig8_commands",
           "fig9_disturbance")


def draw_all(runs: list[RunResult], out: Path, only: set[str] | None = None) -> list[Path]:
    """Draw the figures (``only``: a subset of FIGURES) as PNG and SVG into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    want = set(FIGURES) if only is None else set(only)
    files: list[Path] = []
    first = runs[0]
    truth = first.series.get(topics.TRUTH)
    if truth is not None and "fig3_wind" in want:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        k = _every(len(truth["t"]))
        ax.plot(truth["t"][::k], truth["wind"][::k, 0], label="$d_w$ along $x_b$")
        ax.plot(truth["t"][::k], truth["wind"][::k, 1], label="$d_w$ along $y_b$")
        ax.set_xlabel("time t [s]")
        ax.set_ylabel("wind [m/s]")
        ax.set_title(f"Fig. 3: wind disturbance (seed {first.seed})")
        ax.grid(alpha=0.3)
        ax.legend()
        fig.subplots_adjust(left=0.1, right=0.97, bottom=0.15, top=0.9)
        files += _save(fig, out, "fig3_wind")

    if "fig4_position" in want:
        files += _fig4(runs, out)
    for name, title, key, labels, scale, unit in (
            ("fig5_velocity", "Fig. 5: velocity (earth NED)", "velocity", ["$v_x$", "$v_y$", "$v_z$"], 1.0, "m/s"),
            ("fig6_attitude", "Fig. 6: attitude", "euler", ["roll $\\phi$", "pitch $\\theta$", "yaw $\\psi$"],
             180 / np.pi, "deg"),
            ("fig7_rates", "Fig. 7: body angular rates", "omega", ["p", "q", "r"], 180 / np.pi, "deg/s")):
        if name in want:
            files += _per_axis(runs, out, name, title, key, labels, scale=scale, unit=unit)
    if "fig8_commands" in want:
        files += _fig8(runs, out)
    if "fig9_disturbance" in want:
        files += _fig9(runs, out)
    return files


def _fig4(runs, out):
    first = runs[0]
    fig = plt.figure(figsize=(12, 7))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ref = first.reference
    s = _every(len(first.t))
    ax3.plot(ref[::s, 0], ref[::s, 1], -ref[::s, 2], "k--", lw=1.0, label="reference")
    for i, run in enumerate(runs):
        k = _every(len(run.t))
        ax3.plot(run.position[::k, 0], run.position[::k, 1], -run.position[::k, 2], color=_color(run, i), lw=1.0,
                 label=_label(run))
    ax3.set_xlabel("x (north) [m]")
    ax3.set_ylabel("y (east) [m]")
    ax3.set_zlabel("height -z [m]")
    ax3.legend(fontsize=8)
    axes = [fig.add_subplot(3, 2, 2 * k + 2) for k in range(3)]
    for k, ax in enumerate(axes):
        ax.plot(first.t[::s], ref[::s, k] * (-1 if k == 2 else 1), "k--", lw=1.0, label="reference")
        for i, run in enumerate(runs):
            n = _every(len(run.t))
            ax.plot(run.t[::n], run.position[::n, k] * (-1 if k == 2 else 1), color=_color(run, i), lw=1.0,
                    label=_label(run))
        ax.set_ylabel(["x [m]", "y [m]", "height -z [m]"][k])
        ax.grid(alpha=0.3)
        if k < 2:
            ax.tick_params(labelbottom=False)
        if k > 0:
            ax.sharex(axes[0])
    axes[-1].set_xlabel("time t [s]")
    axes[0].legend(fontsize=7, ncol=4)
    fig.suptitle("Fig. 4: position tracking")
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.08, top=0.92, hspace=0.25, wspace=0.3)
    return _save(fig, out, "fig4_position")


def _fig8(runs, out):
    fig, axes = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
    for i, run in enumerate(runs):
        cmd = run.series.get(topics.COMMAND)
        if cmd is None:
            continue
        n = _every(len(cmd["t"]))
        for j, f in enumerate(("collective", "longitudinal", "lateral", "pedal")):
            axes[j].plot(cmd["t"][::n], cmd[f][::n], color=_color(run, i), lw=0.8, label=_label(run))
    for j, f in enumerate(("$\\delta_{col}$", "$\\delta_{lon}$", "$\\delta_{lat}$", "$\\delta_{ped}$")):
        axes[j].set_ylabel(f"{f} [rad]")
        axes[j].grid(alpha=0.3)
    axes[0].legend(fontsize=8, ncol=3)
    axes[-1].set_xlabel("time t [s]")
    fig.suptitle("Fig. 8: actuator commands")
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.08, top=0.92, hspace=0.25, wspace=0.3)
    return _save(fig, out, "fig8_commands")


def _fig9(runs, out):
    files = []
    with_est = [r for r in runs if topics.ESTIMATE in r.series and topics.TRUTH in r.series]
    if with_est:
        run = next((r for r in with_est if r.mode == "ft_do"), with_est[0])
        est, tru = run.series[topics.ESTIMATE], run.series[topics.TRUTH]
        fig, axes = plt.subplots(3, 2, figsize=(11, 7), sharex=True)
        for j in range(3):
            for c, (key, unit, name) in enumerate((("force", "m/s²", "ΔF"), ("moment", "rad/s²", "ΔM"))):
                ax = axes[j, c]
                n = _every(len(tru["t"]))
                ax.plot(tru["t"][::n], tru[key][::n, j], "k", lw=1.0, label="truth")
                ax.plot(est["t"][::n], est[key][::n, j], color="tab:orange", lw=0.8, label="HOSMDO estimate")
                ax.set_ylabel(f"{name}{'xyz'[j]} [{unit}]")
                ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=8)
        axes[-1, 0].set_xlabel("time t [s]")
        axes[-1, 1].set_xlabel("time t [s]")
        axes[0, 0].set_title("force disturbance (earth)")
        axes[0, 1].set_title("moment disturbance (body)")
        fig.suptitle(f"Disturbance estimate vs truth ({_label(run)}, {run.path.name})")
        fig.subplots_adjust(left=0.1, right=0.97, bottom=0.08, top=0.92, hspace=0.25, wspace=0.3)
        files += _save(fig, out, "fig9_disturbance")
    return files
