"""The figures of ``coop sim --plot``, drawn with matplotlib from a Run's (or a Recording's)
arrays: end-effector paths, end-effector coordinates, consensus error per edge (log scale),
joint coordinates, and energy (physical H and closed-loop storage per agent, channel energy per
edge). Agent i has colour i of Tableau-10 in every figure, as in coop's own PNGs.

    >>> from coop import plot                                  # doctest: +SKIP
    >>> figs = plot.figures(run, title="s2")                   # doctest: +SKIP
    >>> plot.save(figs, "out/")                                # doctest: +SKIP
"""

from __future__ import annotations

import os
from typing import Dict, Optional

import numpy as np

FIGURE_FILES = (
    "paths.png",
    "coordinates.png",
    "consensus_error.png",
    "joints.png",
    "energy.png",
)


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("coop.plot needs matplotlib (pip install matplotlib)") from e
    return plt


def _color(i: int) -> str:
    return f"C{i % 10}"


def figures(run, title: Optional[str] = None) -> Dict[str, object]:
    """The five figures of ``--plot`` for ``run`` (a coop.Run or coop.Recording), by file name."""
    plt = _pyplot()
    head = f"{title}: " if title else ""
    agents = list(run.agents.items())
    out = {}

    fig, ax = plt.subplots(figsize=(9, 8))
    for i, (name, a) in enumerate(agents):
        z = a["z"]
        ax.plot(z[:, 0], z[:, 1], color=_color(i), label=name)
        ax.plot(z[0, 0], z[0, 1], "o", color=_color(i))
        ax.plot(z[-1, 0], z[-1, 1], "x", color=_color(i))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(head + "end-effector paths")
    ax.legend()
    out["paths.png"] = fig

    fig, axes = plt.subplots(2, 1, figsize=(10, 7.5), sharex=True)
    for c, ax in enumerate(axes):
        for i, (name, a) in enumerate(agents):
            ax.plot(a["t"], a["z"][:, c], color=_color(i), label=name)
        ax.set_ylabel(f"{'xy'[c]} (m)")
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title(head + "end-effector coordinates")
    axes[0].legend()
    out["coordinates.png"] = fig

    fig, ax = plt.subplots(figsize=(10, 7.5))
    for j, e in enumerate(run.edges):
        err = np.where(e["error_m"] > 0, e["error_m"], np.nan)
        ax.semilogy(e["t"], err, color=_color(j), label=f"{e['a']}-{e['b']}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("|z_a - z_b + z*| (m)")
    ax.set_title(head + "consensus error per edge")
    ax.legend()
    out["consensus_error.png"] = fig

    fig, axes = plt.subplots(len(agents), 1, figsize=(10, 7.5), sharex=True, squeeze=False)
    for i, (name, a) in enumerate(agents):
        ax = axes[i, 0]
        for k in range(a["q"].shape[1]):
            ax.plot(a["t"], a["q"][:, k], label=f"q{k + 1}")
        ax.set_ylabel(f"{name}: q")
        ax.legend(loc="right")
    axes[-1, 0].set_xlabel("t (s)")
    axes[0, 0].set_title(head + "joint coordinates")
    out["joints.png"] = fig

    fig, axes = plt.subplots(2, 1, figsize=(10, 7.5), sharex=True)
    for i, (name, a) in enumerate(agents):
        axes[0].plot(a["t"], a["energy_j"], color=_color(i), label=f"{name} H")
        axes[0].plot(a["t"], a["storage_j"], "--", color=_color(i), label=f"{name} storage")
    axes[0].set_ylabel("J")
    axes[0].legend()
    for j, e in enumerate(run.edges):
        axes[1].plot(e["t"], e["channel_energy_j"], color=_color(j), label=f"{e['a']}-{e['b']}")
    axes[1].set_ylabel("channel energy (J)")
    axes[1].set_xlabel("t (s)")
    axes[1].legend()
    axes[0].set_title(head + "energy")
    out["energy.png"] = fig
    return out


def save(figs: Dict[str, object], directory: str) -> None:
    """Writes each figure as a PNG into ``directory`` (created if absent)."""
    os.makedirs(directory, exist_ok=True)
    for name, fig in figs.items():
        fig.savefig(os.path.join(directory, name), dpi=100)
