"""The Domain I figure: seconds to N compliant points against the biased fraction (Fig. 6)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from ipd_drake import atomic


def plot_sampling_study(tables: pd.DataFrame | Sequence[pd.DataFrame], path: str | os.PathLike,
                        *, published: dict[str, pd.DataFrame] | None = None,
                        title: str = "") -> Path:
    """Writes a PNG in the layout of the paper's Fig. 6: seconds to N points vs bias fraction.

    One panel per task; our measurements (one line per table, or per label when the tables
    carry a ``label`` column; the min-max band of the repeats when there are several) on the
    left axis; the authors' per-subject curves, when given in
    ``published`` ({task: :func:`load_published_results` table}), dashed on a right axis (their
    hardware and implementation differ by orders of magnitude).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if isinstance(tables, pd.DataFrame):
        tables = [tables]
    table = pd.concat(list(tables), ignore_index=True)
    if "label" not in table.columns:
        table = table.assign(label="ipd_drake")
    tasks = list(dict.fromkeys(table["task"]))
    fig, axes = plt.subplots(1, len(tasks), figsize=(6.2 * len(tasks), 4.6), dpi=110,
                             squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        rows = table[table["task"] == task]
        points = int(rows["compliant_points"].max()) if len(rows) else 0
        for label, group in rows.groupby("label", sort=False):
            group = group.sort_values("bias_fraction")
            lines = ax.plot(group["bias_fraction"], group["seconds"], "o-", lw=2.5,
                            label=str(label))
            if "repeats" in group.columns and (group["repeats"] > 1).any():
                ax.fill_between(group["bias_fraction"], group["seconds_min"],
                                group["seconds_max"], color=lines[0].get_color(), alpha=0.2,
                                lw=0, label=f"{label}: min-max of repeats")
            capped = group[group["capped"].astype(bool)]
            if len(capped):
                ax.plot(capped["bias_fraction"], capped["seconds"], "kx", ms=10,
                        label="capped")
        ax.set_xlabel("fraction of candidates from the demonstration KDE")
        ax.set_ylabel(f"seconds to {points} compliant points (this machine)")
        ax.set_ylim(bottom=0)
        ax.set_xlim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        name = {"orientation": "Upright orientation constraint",
                "glue": "Glue application constraint"}.get(task, task)
        ax.set_title(name)
        handles, labels = ax.get_legend_handles_labels()
        if published and task in published:
            ax2 = ax.twinx()
            for subject, group in published[task].groupby("subject", sort=False):
                group = group.sort_values("bias_fraction")
                ax2.plot(group["bias_fraction"], group["seconds"], "--", lw=1.2, alpha=0.7,
                         label=f"paper, {subject}")
            ax2.set_ylabel("paper's seconds to 1000 points (their hardware)")
            ax2.set_ylim(bottom=0)
            h2, l2 = ax2.get_legend_handles_labels()
            handles, labels = handles + h2, labels + l2
        ax.legend(handles, labels, fontsize=8, loc="upper right")
    fig.suptitle(title or "Domain I: time to sample constraint-compliant points vs. bias "
                          "(paper Fig. 6 layout)", fontsize=10)
    fig.tight_layout()
    try:
        with atomic.replacing(path) as tmp:
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)
    return Path(path)
