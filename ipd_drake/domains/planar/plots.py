"""PNG figures of finished results (matplotlib, Agg). Nothing computational imports this."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ipd_drake import atomic
from ipd_drake.domains.planar.world import PlanarDomain  # noqa: E402
from ipd_drake.lfd.demonstrations import Demonstration  # noqa: E402

CONSTRAINT_COLOURS = {1: "tab:red", 2: "tab:green", 3: "tab:blue"}


def draw_planar_domain(ax, domain: PlanarDomain) -> None:
    """Draws the constraint segments, target, start and goal in the world frame (y up)."""
    c = domain.config
    ax.plot([c.c1_x_px] * 2, domain.c1_y_range, color=CONSTRAINT_COLOURS[1], lw=6, alpha=0.35,
            label="c1")
    for k, y in enumerate(domain.c2_y_values):
        ax.plot(domain.c2_x_range, [y, y], color=CONSTRAINT_COLOURS[2], lw=6, alpha=0.35,
                label="c2" if k == 0 else None)
    ax.plot([c.c3_x_px] * 2, domain.c3_y_range, color=CONSTRAINT_COLOURS[3], lw=6, alpha=0.35,
            label="c3")
    ax.plot(*domain.target_xy, "kx", ms=12, mew=3)
    ax.plot(*domain.start[:2], "ko", ms=8)
    ax.plot(*domain.goal[:2], "k*", ms=14)
    ax.set_xlim(domain.lower[0], domain.upper[0])
    ax.set_ylim(domain.lower[1], domain.upper[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (px)")
    ax.set_ylabel("y (px, up)")


def plot_planar_run(path: str | Path, *, domain: PlanarDomain,
                    demos: Sequence[Demonstration] = (), model=None, plan=None,
                    title: str = "") -> Path:
    """Writes a PNG: demonstrations, transition-keyframe samples, intersection points, path."""
    fig, ax = plt.subplots(figsize=(10, 6), dpi=110)
    draw_planar_domain(ax, domain)
    for k, d in enumerate(demos):
        ax.plot(d.configurations[:, 0], d.configurations[:, 1], color="0.55", lw=0.8,
                alpha=0.8, label="demonstrations" if k == 0 else None)
    if model is not None:
        for k, t in enumerate(model.transitions):
            s = np.asarray(t.samples)
            ax.scatter(s[:, 0], s[:, 1], s=18, marker="s", color="tab:orange", alpha=0.8,
                       label="transition keyframes" if k == 0 else None, zorder=3)
    if plan is not None and len(plan.path):
        ax.plot(plan.path[:, 0], plan.path[:, 1], color="k", lw=1.8, label="planned path",
                zorder=4)
    if plan is not None:
        for k, ip in enumerate(plan.intersection_points):
            ax.plot(ip.q[0], ip.q[1], "o", ms=9, mfc="gold", mec="k", zorder=5,
                    label="intersection points" if k == 0 else None)
    ax.legend(loc="lower right", fontsize=8)
    if title:
        ax.set_title(title)
    try:
        with atomic.replacing(path) as tmp:
            fig.savefig(tmp, format="png", bbox_inches="tight")
    finally:
        plt.close(fig)
    return Path(path)
