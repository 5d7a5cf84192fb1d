"""Matplotlib figures of a run: the panels of the paper's Figs. 2 and 3, and comparisons.

All functions return the :class:`matplotlib.figure.Figure` and, given ``path``, save it as
PNG. Matplotlib falls back to its Agg backend where there is no display, so they work
headless; in a notebook they show inline.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np

from rasmc.results import SimulationResult

__all__ = [
    "PANELS",
    "plot_comparison",
    "plot_lyapunov",
    "plot_panel",
    "plot_result",
    "save_figures",
]

#: The paper's panels, in order: (a) … (e).
PANELS = ("position_errors", "velocity_errors", "sliding", "estimates", "torques")

_TITLES = {
    "position_errors": "(a) Position errors e = q − q_d [rad]",
    "velocity_errors": "(b) Velocity errors ė [rad/s]",
    "sliding": "(c) Sliding variables s_i [rad/s]",
    "estimates": "(d) Parameter estimates θ̂_E (dashed: true)",
    "torques": "(e) Control torques τ [N·m]",
}


def _phi_of(result: SimulationResult):
    ctrl = result.scenario.get("controller", {})
    return ctrl.get("phi")


def plot_panel(result: SimulationResult, panel: str, ax=None):
    """Draw one of :data:`PANELS` on ``ax`` (a new axes if ``None``); returns the axes."""
    if panel not in PANELS:
        raise ValueError(f"Unknown panel {panel!r}; panels are {PANELS}.")
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3.2))
    t = result.t
    joints = result.joint_names
    if panel == "position_errors":
        for i, n in enumerate(joints):
            ax.plot(t, result.e[:, i], label=n)
    elif panel == "velocity_errors":
        for i, n in enumerate(joints):
            ax.plot(t, result.e_dot[:, i], label=n)
    elif panel == "sliding":
        phi = _phi_of(result)
        for i, n in enumerate(joints):
            (line,) = ax.plot(t, result.S[:, i], label=f"s{i + 1} ({n})")
            if phi is not None:
                ax.axhline(phi[i], color=line.get_color(), ls=":", lw=0.8)
                ax.axhline(-phi[i], color=line.get_color(), ls=":", lw=0.8)
    elif panel == "estimates":
        names = result.estimated_names
        if not names:
            ax.text(0.5, 0.5, "no estimated parameters", ha="center", transform=ax.transAxes)
        for j, n in enumerate(names[:12]):
            (line,) = ax.plot(t, result.theta_hat[:, j], label=f"{n}")
            ax.plot(t, result.theta_true[:, j], ls="--", color=line.get_color(), lw=1)
    else:
        for i, n in enumerate(joints):
            ax.plot(t, result.tau[:, i], label=n, lw=0.8)
    ax.set_title(_TITLES[panel], fontsize=9)
    ax.set_xlabel("t [s]", fontsize=8)
    ax.grid(alpha=0.3)
    ax.tick_params(labelsize=7)
    if ax.lines and (len(joints) <= 9 or panel == "estimates"):
        ax.legend(fontsize=6, ncol=2 if len(ax.lines) > 6 else 1, loc="best")
    return ax


def plot_result(
    result: SimulationResult,
    path: str | os.PathLike | None = None,
    *,
    title: str | None = None,
    panels: Sequence[str] = PANELS,
):
    """The paper's Fig. 2/3 panels (a)–(e) in one figure (plus V(t) in the sixth cell)."""
    fig, axes = plt.subplots(3, 2, figsize=(11, 9.5), constrained_layout=True)
    flat = axes.ravel()
    for ax, panel in zip(flat, panels, strict=False):
        plot_panel(result, panel, ax)
    if len(panels) < 6:
        plot_lyapunov(result, ax=flat[len(panels)])
    for ax in flat[len(panels) + 1 :]:
        ax.axis("off")
    fig.suptitle(title or _default_title(result), fontsize=11)
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


def save_figures(result: SimulationResult, folder: str | os.PathLike, title: str | None = None):
    """Write ``figure.png`` (:func:`plot_result`) and one PNG per panel into ``folder``."""
    plt.close(plot_result(result, os.path.join(folder, "figure.png"), title=title))
    for panel in PANELS:
        ax = plot_panel(result, panel)
        ax.figure.tight_layout()
        ax.figure.savefig(os.path.join(folder, f"{panel}.png"), dpi=110)
        plt.close(ax.figure)


def plot_lyapunov(result: SimulationResult, path=None, ax=None):
    """``V(t)`` of eq. (13) (and ``V_φ`` of eq. (26)) on a log scale."""
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(6, 3.2), constrained_layout=True)
    if np.all(np.isnan(result.V)):
        ax.text(0.5, 0.5, "V not defined for this controller", ha="center", transform=ax.transAxes)
    else:
        ax.semilogy(result.t, np.maximum(result.V, 1e-12), label="V (eq. 13)")
        if _phi_of(result) is not None:
            ax.semilogy(result.t, np.maximum(result.V_phi, 1e-12), label="V_φ (eq. 26)", ls="--")
        ax.legend(fontsize=7)
    ax.set_title("(f) Lyapunov function with the plant's true M and θ", fontsize=9)
    ax.set_xlabel("t [s]", fontsize=8)
    ax.grid(alpha=0.3, which="both")
    ax.tick_params(labelsize=7)
    if own and path is not None:
        ax.figure.savefig(path, dpi=110)
    return ax.figure


def plot_comparison(
    results: Mapping[str, SimulationResult],
    path: str | os.PathLike | None = None,
    *,
    title: str = "Tracking error norm",
):
    """``‖e(t)‖`` and ``‖τ(t)‖`` of several runs of the same scenario, one line per run."""
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
    for label, res in results.items():
        ax1.semilogy(res.t, np.maximum(np.linalg.norm(res.e, axis=1), 1e-9), label=label)
        ax2.plot(res.t, np.linalg.norm(res.tau, axis=1), label=label, lw=0.8)
    ax1.set_ylabel("‖e‖ [rad]")
    ax2.set_ylabel("‖τ‖ [N·m]")
    ax2.set_xlabel("t [s]")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.suptitle(title)
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


def _default_title(result: SimulationResult) -> str:
    sc = result.scenario
    robot = sc.get("plant", {}).get("robot", {}).get("name", "robot")
    ctrl = sc.get("controller", {}).get("type", "controller")
    return f"{robot} — {ctrl}"
