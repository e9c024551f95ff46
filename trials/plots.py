"""Figures like seed 1's Fig. 5 (SS energy per phase) and Fig. 6 (midstance speed vs target)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from gait.phase import Phase  # noqa: E402
from gait.trajectory import PHASE_NAMES  # noqa: E402

LABELS = {"condition_1": "proposed, Condition 1", "condition_2": "proposed, Condition 2",
          "linear_length": "linear length (App. F)", "cubic_spline": "cubic spline", "bezier": "Bézier"}
COLORS = {"condition_1": "tab:red", "condition_2": "tab:orange", "linear_length": "tab:blue",
          "cubic_spline": "tab:green", "bezier": "tab:purple"}


def plot_energy(traces: dict[str, dict], out_dir: Path, speed: float) -> Path:
    """Fig. 5: energy through one steady single support per method, offset to start at 0."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=False)
    for method, tr in traces.items():
        phase, t, e = tr["phase"], tr["t"], tr["energy"]
        ss_starts = np.flatnonzero((phase[1:] == Phase.SS_I) & (phase[:-1] == Phase.DS)) + 1
        if len(ss_starts) == 0:
            continue
        start = ss_starts[min(2, len(ss_starts) - 1)] if method.startswith("condition") else ss_starts[0]
        end = start
        while end < len(phase) and phase[end] != Phase.DS:
            end += 1
        sl = slice(start, end)
        for ax, ph in zip(axes, (Phase.SS_I, Phase.SS_II), strict=True):
            m = phase[sl] == ph
            if m.any():
                ax.plot(t[sl][m] - t[sl][m][0], e[sl][m] - e[sl][m][0], label=LABELS.get(method, method),
                        color=COLORS.get(method))
    for ax, name in zip(axes, PHASE_NAMES[:2], strict=True):
        ax.set_title(f"swing phase ({name})")
        ax.set_xlabel("time in phase [s]")
        ax.set_ylabel("energy change [J]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Single-support energy at {speed} m/s (seed 1 Fig. 5)")
    fig.tight_layout()
    path = out_dir / "energy_fig5.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_tracking(report: dict, out_dir: Path) -> Path:
    """Fig. 6: mean +- SD midstance speed against the target, one panel per method."""
    methods = list(dict.fromkeys(r["method"] for r in report["results"]))
    fig, axes = plt.subplots(1, len(methods), figsize=(3.2 * len(methods), 3.4), sharey=True, squeeze=False)
    for ax, method in zip(axes[0], methods, strict=True):
        rows = [r for r in report["results"] if r["method"] == method]
        tgt = np.array([r["target"] for r in rows])
        mean = np.array([np.nan if r["mean"] is None else r["mean"] for r in rows])
        sd = np.array([np.nan if r["sd"] is None else r["sd"] for r in rows])
        fell = np.array([r["fell"] for r in rows])
        ax.plot([0, tgt.max() * 1.1], [0, tgt.max() * 1.1], "k--", lw=0.8)
        ax.errorbar(tgt[~fell], mean[~fell], yerr=sd[~fell], fmt="o", ms=3, label="walked")
        if fell.any():
            ax.plot(tgt[fell], np.where(np.isnan(mean[fell]), 0, mean[fell]), "rx", label="fell")
        ax.set_title(LABELS.get(method, method), fontsize=9)
        ax.set_xlabel("target [m/s]")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("midstance speed [m/s]")
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f"Speed tracking (seed 1 Fig. 6), energy offset {report['energy_offset_J']:+.3f} J")
    fig.tight_layout()
    path = out_dir / "tracking_fig6.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
