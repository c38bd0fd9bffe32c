"""Evaluation metrics of the paper (success, path length, A2S, A2F, time) and their summary tables.

Everything here is a pure function of finished results (paths, constraints, records), so it is
tested on hand-made inputs and never plans anything.

Conventions (see ``shared/reference/paper_facts.md``, Domain II):

* **Path length.** :func:`path_length_xy` is the geometric length in the plane (px). The authors
  reported :func:`path_length_paper_planar`: the sum of the norms of consecutive differences of
  their stored (x px, y_screen px, theta deg in [0, 360)) rows, wrap jumps of the heading
  included (about 58 % of their reported length). Convert our world-frame paths with
  :func:`planar_world_to_paper` first. :func:`path_length` is the plain sum of step norms over all
  coordinates (e.g. joint space, rad, their Domain III convention).
* **Adherence to Style (A2S).** :func:`a2s` is the FastDTW distance (radius 1, L1 point distance,
  the ``fastdtw`` package's compiled implementation, see :mod:`ipd_drake.dtw`) between the planned
  path's xy and the gold demonstration's xy, with the **planned path as the first series** and the
  gold demonstration taken **row by row as stored, including the rows that repeat a timestamp**
  (about a third of them; dropping them changes A2S by ~30 %). Read that reference with
  :func:`read_planar_reference`, not through :class:`~ipd_drake.demonstrations.Demonstration`,
  whose times must be strictly increasing. Flipping y (y_world = height - y_screen) preserves
  every L1 / L2 point distance, so world-to-world and screen-to-screen give the same A2S.
* **Adherence to Form (A2F).** :func:`a2f` is the share of path points that satisfy the constraint
  of the segment they belong to; :func:`densify` helps evaluate it along interpolated edges.
* **Summaries.** :class:`TrialMetrics` is one flat record per trial with pessimistic defaults;
  :func:`summarize` groups records by condition (success rate over all trials, the other metrics
  over successful trials, as in the paper's Table II), and :func:`format_paper_table` lays the
  summary out like Table II / III, as a DataFrame and as Markdown.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd

from ipd_drake.constraints import ManifoldConstraint, is_satisfied
from ipd_drake.domains.planar import screen_to_world, world_to_screen
from ipd_drake.dtw import dtw, fastdtw

_logger = logging.getLogger(__name__)

# ----------------------------------------------------------------------------- path length


def _as_path(path, *, min_columns: int = 1, name: str = "path") -> np.ndarray:
    p = np.asarray(path, dtype=float)
    if p.ndim == 1:
        p = p[:, None]
    if p.ndim != 2 or p.shape[1] < min_columns:
        raise ValueError(f"{name} must have shape (N, >= {min_columns}); got {np.shape(path)}")
    return p


def path_length(path) -> float:
    """Sum of the Euclidean norms of consecutive differences over all coordinates.

    Args:
        path: (N, n) points (any units; N = 0 or 1 gives 0).

    Returns:
        The length in the path's units (e.g. rad for joint paths).
    """
    p = _as_path(path)
    if len(p) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def path_length_xy(path_world) -> float:
    """Geometric length in the plane: sum of the norms of the xy steps (px).

    Args:
        path_world: (N, >= 2) points whose first two columns are x, y (px, either y convention).
    """
    p = _as_path(path_world, min_columns=2, name="path_world")
    return path_length(p[:, :2])


def planar_world_to_paper(path_world, *, height_px: float = 1000.0) -> np.ndarray:
    """Our planar world path (x px, y px up, theta rad) -> the authors' stored rows.

    Args:
        path_world: (N, 3) world-frame configurations.
        height_px: World height (px) used for the y flip.

    Returns:
        (N, 3) rows (x px, y_screen px, theta deg in [0, 360)), the form their trial files store.
    """
    p = _as_path(path_world, min_columns=3, name="path_world")
    return world_to_screen(p[:, :3], height_px)


def path_length_paper_planar(path_screen_deg) -> float:
    """The authors' Domain II path length: step norms of (x, y, theta in degrees as stored).

    The heading is used as stored (degrees in [0, 360)), so a 359 -> 0 wrap adds ~359 "px".
    This reproduces their reported ``path_length`` values to floating-point precision.

    Args:
        path_screen_deg: (N, 3) rows (x px, y_screen px, theta deg); for our world-frame paths
            pass ``planar_world_to_paper(path_world)``.
    """
    p = _as_path(path_screen_deg, min_columns=3, name="path_screen_deg")
    return path_length(p[:, :3])


# ----------------------------------------------------------------------------- A2S


def read_planar_reference(path: str | os.PathLike, *, frame: Literal["world", "screen"] = "world",
                          height_px: float = 1000.0) -> np.ndarray:
    """Every row of an authors' planar demonstration file, as the A2S reference.

    Unlike the demonstration importer, this keeps the rows that repeat the previous timestamp:
    the authors' A2S used the file row by row.

    Args:
        path: A JSON list of ``{"robot": {"time", "x", "y", "theta"}, ...}`` objects
            (``*_demo.json``).
        frame: ``"world"`` (x px, y px up, theta rad wrapped) or ``"screen"`` (x px, y px down,
            theta deg exactly as stored).
        height_px: World height (px) for the y flip.

    Returns:
        (N, 3) configurations, one per stored row.

    Raises:
        ValueError: The file is not a non-empty list of rows with numeric robot x, y, theta.
    """
    path = Path(path)
    with path.open("r", encoding="utf-8") as f:
        data = json.load(f)
    if not isinstance(data, list) or not data:
        raise ValueError(f"{path}: expected a non-empty JSON list of ticks")
    rows = np.empty((len(data), 3))
    for k, tick in enumerate(data):
        robot = tick.get("robot") if isinstance(tick, Mapping) else None
        if not isinstance(robot, Mapping):
            raise ValueError(f"{path}: row {k} has no 'robot' object")
        for c, key in enumerate(("x", "y", "theta")):
            value = robot.get(key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise ValueError(f"{path}: row {k}: robot.{key} is not a finite number: {value!r}")
            rows[k, c] = value
    _logger.debug(f"read {len(rows)} reference rows from {path}")
    if frame == "screen":
        return rows
    if frame == "world":
        return screen_to_world(rows, height_px)
    raise ValueError(f"frame must be 'world' or 'screen'; got {frame!r}")


def a2s(path, reference, *, method: Literal["fastdtw", "dtw"] = "fastdtw", radius: int = 1,
        metric: Literal["l1", "euclidean"] = "l1",
        variant: Literal["compiled", "python"] = "compiled") -> float:
    """Adherence to Style: DTW distance between the xy of a path and of a reference.

    The defaults reproduce the paper's A2S (FastDTW, radius 1, L1, compiled ``fastdtw``). Both
    inputs must use the same y convention (world with world, or screen with screen); the result
    is the same either way.

    Args:
        path: (N, >= 2) planned path; columns 0 and 1 are x and y (px).
        reference: (M, >= 2) reference demonstration, every stored row (see
            :func:`read_planar_reference`).
        method: ``"fastdtw"`` (the paper) or ``"dtw"`` (exact).
        radius: FastDTW radius.
        metric: Point distance, ``"l1"`` (the paper) or ``"euclidean"``.
        variant: Which ``fastdtw`` implementation to mimic (see :mod:`ipd_drake.dtw`).

    Returns:
        The DTW distance (px); lower is closer to the demonstrated style.
    """
    p = _as_path(path, min_columns=2)[:, :2]
    r = _as_path(reference, min_columns=2, name="reference")[:, :2]
    if method == "fastdtw":
        return fastdtw(p, r, radius=radius, metric=metric, variant=variant).distance
    if method == "dtw":
        return dtw(p, r, metric=metric, variant=variant).distance
    raise ValueError(f"method must be 'fastdtw' or 'dtw'; got {method!r}")


# ----------------------------------------------------------------------------- A2F


def a2f(path, constraints: ManifoldConstraint | Sequence[ManifoldConstraint], *,
        segment_index=None, tolerance_scale: float = 1.0) -> float:
    """Adherence to Form: the share of path points that satisfy their active constraint.

    Args:
        path: (N, nq) configurations.
        constraints: One :class:`~ipd_drake.constraints.ManifoldConstraint` for every point;
            or, with ``segment_index``, one per segment; or a single constraint for all points.
            Use :class:`~ipd_drake.constraints.Unconstrained` (always satisfied) for free
            segments.
        segment_index: Optional (N,) ints: point k is checked against
            ``constraints[segment_index[k]]``.
        tolerance_scale: A point passes when every |residual| <= scale * tolerance.

    Returns:
        The share in [0, 1] (NaN for an empty path).
    """
    q = _as_path(path)
    n = len(q)
    if isinstance(constraints, ManifoldConstraint):
        per_point: Sequence[ManifoldConstraint] = [constraints] * n
    elif segment_index is not None:
        idx = np.asarray(segment_index)
        if idx.shape != (n,) or (n and not np.issubdtype(idx.dtype, np.integer)):
            raise ValueError(f"segment_index must be (N={n},) integers; got shape {idx.shape} "
                             f"dtype {idx.dtype}")
        if n and (idx.min() < 0 or idx.max() >= len(constraints)):
            raise ValueError(f"segment_index values must lie in [0, {len(constraints)}); got "
                             f"[{idx.min()}, {idx.max()}]")
        per_point = [constraints[int(i)] for i in idx]
    else:
        if len(constraints) != n:
            raise ValueError(f"got {len(constraints)} constraints for {n} points; pass one per "
                             "point, or segment_index")
        per_point = constraints
    if n == 0:
        return math.nan
    ok = sum(is_satisfied(c, q[k], scale=tolerance_scale) for k, c in enumerate(per_point))
    return ok / n


InterpolateFn = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
DistanceFn = Callable[[np.ndarray, np.ndarray], float]


def densify(path, max_step: float, *, interpolate_fn: InterpolateFn | None = None,
            distance_fn: DistanceFn | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Inserts interpolated points so consecutive points are at most ``max_step`` apart.

    Args:
        path: (N, nq) points.
        max_step: Largest allowed distance between consecutive output points (> 0).
        interpolate_fn: ``interpolate_fn(q_from, q_to, s) -> (K, nq)`` for s (K,) in (0, 1),
            e.g. ``PlanarDomain.interpolate`` (heading along the short arc); default linear.
        distance_fn: ``distance_fn(q_from, q_to) -> float`` measuring an edge; default the
            Euclidean norm of the difference.

    Returns:
        ``(dense, source_index)``: (L, nq) points that start with ``path[0]``, keep every original
        point exactly and insert the interpolated ones between them, and (L,) ints, the index of
        the original point at or before each output point (so ``segment_index[source_index]``
        carries a per-point segment label over).
    """
    q = _as_path(path)
    if not max_step > 0:
        raise ValueError(f"max_step must be > 0; got {max_step}")
    if len(q) < 2:
        return q.copy(), np.zeros(len(q), dtype=np.int64)
    pieces = [q[:1]]
    sources = [np.zeros(1, dtype=np.int64)]
    for i in range(len(q) - 1):
        a, b = q[i], q[i + 1]
        d = float(distance_fn(a, b)) if distance_fn is not None else float(np.linalg.norm(b - a))
        k = max(1, math.ceil(d / max_step))
        if k > 1:
            s = np.arange(1, k) / k
            if interpolate_fn is None:
                inner = a[None, :] + s[:, None] * (b - a)[None, :]
            else:
                inner = np.asarray(interpolate_fn(a, b, s), dtype=float).reshape(k - 1, q.shape[1])
            pieces.append(inner)
            sources.append(np.full(k - 1, i, dtype=np.int64))
        pieces.append(q[i + 1:i + 2])
        sources.append(np.array([i + 1], dtype=np.int64))
    return np.concatenate(pieces), np.concatenate(sources)


# ----------------------------------------------------------------------------- records


RESULT_COLUMNS = ("domain", "participant", "sampling", "ip_method", "obstacle", "trial", "seed",
                  "success", "path_length", "a2s", "a2f", "planning_time_s", "failure_reason")
METRIC_COLUMNS = ("path_length", "a2s", "a2f", "planning_time_s")
GROUP_COLUMNS = ("domain", "obstacle", "sampling", "ip_method")


@dataclasses.dataclass
class TrialMetrics:
    """One trial's flat record. Defaults are pessimistic: a record nobody filled in is a failure.

    Attributes:
        domain: Domain name ("planar", "pouring", ...).
        participant: Demonstrator id whose demonstrations trained the model.
        sampling: "biased" (from the demonstration KDE) or "uniform".
        ip_method: Intersection-point method: "KF" (keyframe), "CO" (constrained optimisation)
            or "OO" (Omega Optimization).
        obstacle: Whether the optional obstacle was present (Domain III).
        trial: Trial number within its condition.
        seed: Random seed of the trial.
        success: Whether the trial succeeded (planar: final xy within 50 px of the goal).
        path_length: Path length in the domain's reporting convention (NaN when none).
        a2s: Adherence to Style, DTW distance to the gold demonstration (NaN when none).
        a2f: Adherence to Form, share in [0, 1] of points on their constraint (NaN when none).
        planning_time_s: Wall time from the first segment to the last, intersection-point
            optimisation included (s; inf when planning did not finish).
        failure_reason: Why it failed ("" on success).
    """

    domain: str = ""
    participant: str = ""
    sampling: str = ""
    ip_method: str = ""
    obstacle: bool = False
    trial: int = -1
    seed: int = -1
    success: bool = False
    path_length: float = math.nan
    a2s: float = math.nan
    a2f: float = math.nan
    planning_time_s: float = math.inf
    failure_reason: str = "not evaluated"

    def to_record(self) -> dict[str, Any]:
        """A flat dict with the :data:`RESULT_COLUMNS` keys."""
        return dataclasses.asdict(self)


def to_dataframe(results: pd.DataFrame | Iterable[TrialMetrics | Mapping[str, Any]]
                 ) -> pd.DataFrame:
    """Records -> a DataFrame with at least the :data:`RESULT_COLUMNS` (defaults filled in)."""
    if isinstance(results, pd.DataFrame):
        df = results.copy()
    else:
        records = [r.to_record() if isinstance(r, TrialMetrics) else dict(r) for r in results]
        df = pd.DataFrame.from_records(records)
    defaults = TrialMetrics().to_record()
    for col in RESULT_COLUMNS:
        if col not in df.columns:
            df[col] = defaults[col]
    return df


def summarize(results: pd.DataFrame | Iterable[TrialMetrics | Mapping[str, Any]], *,
              by: Sequence[str] = GROUP_COLUMNS,
              metrics_over: Literal["successful", "finished"] = "successful",
              ddof: int = 1) -> pd.DataFrame:
    """Per-condition statistics of trial records.

    Args:
        results: A DataFrame with the :data:`RESULT_COLUMNS`, or TrialMetrics / dict records.
        by: Grouping columns (missing ones take the TrialMetrics defaults).
        metrics_over: Which trials the metric statistics use: ``"successful"`` (the paper's
            Table II) or ``"finished"`` (trials with a finite path length, as the authors'
            Table III averaged).
        ddof: Delta degrees of freedom of the standard deviations (1: sample std, pandas').

    Returns:
        One row per group, sorted by ``by``, with the group columns, ``num_trials``,
        ``num_success``, ``success_rate`` (over all trials), ``num_evaluated`` (the trials the
        metrics use), and ``{metric}_mean``, ``{metric}_std``, ``{metric}_median`` for each of
        :data:`METRIC_COLUMNS` (NaN when no trial qualifies; NaN and infinite values ignored).
    """
    df = to_dataframe(results)
    by = list(by)
    df["success"] = df["success"].astype(bool)
    rows = []
    if df.empty:
        columns = by + ["num_trials", "num_success", "success_rate", "num_evaluated"] + [
            f"{m}_{s}" for m in METRIC_COLUMNS for s in ("mean", "std", "median")]
        return pd.DataFrame(columns=columns)
    for key, group in df.groupby(by, dropna=False, sort=True):
        key = key if isinstance(key, tuple) else (key,)
        row: dict[str, Any] = dict(zip(by, key, strict=True))
        row["num_trials"] = len(group)
        row["num_success"] = int(group["success"].sum())
        row["success_rate"] = row["num_success"] / len(group)
        if metrics_over == "successful":
            evaluated = group[group["success"]]
        elif metrics_over == "finished":
            evaluated = group[np.isfinite(group["path_length"].astype(float))]
        else:
            raise ValueError(f"metrics_over must be 'successful' or 'finished'; got "
                             f"{metrics_over!r}")
        row["num_evaluated"] = len(evaluated)
        for m in METRIC_COLUMNS:
            v = evaluated[m].astype(float).to_numpy()
            v = v[np.isfinite(v)]
            row[f"{m}_mean"] = float(np.mean(v)) if len(v) else math.nan
            row[f"{m}_std"] = float(np.std(v, ddof=ddof)) if len(v) > ddof else math.nan
            row[f"{m}_median"] = float(np.median(v)) if len(v) else math.nan
        rows.append(row)
    return pd.DataFrame(rows)


# Display order of the paper's tables; values not listed follow in sorted order.
_ORDER = {
    "obstacle": [True, False],
    "sampling": ["biased", "uniform"],
    "ip_method": ["KF", "CO", "OO"],
}


def _order_key(column: str, value: Any) -> tuple[int, str]:
    preferred = _ORDER.get(column, [])
    return (preferred.index(value), "") if value in preferred else (len(preferred), str(value))


def _fmt(value: float, decimals: int) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{value:.{decimals}f}"


def _pm(mean: float, std: float, decimals: int) -> str:
    if mean is None or math.isnan(mean):
        return "-"
    if std is None or math.isnan(std):
        return _fmt(mean, decimals)
    return f"{mean:.{decimals}f} ± {std:.{decimals}f}"


def _success_pct(rate: float) -> str:
    pct = 100.0 * rate
    return f"{pct:.0f}" if abs(pct - round(pct)) < 1e-9 else f"{pct:.1f}"


def format_paper_table(summary_or_results, *, path_length_decimals: int = 0,
                       a2s_decimals: int = 0, time_decimals: int = 2,
                       include_obstacle: bool | None = None,
                       include_domain: bool | None = None) -> tuple[pd.DataFrame, str]:
    """Lays a summary out like the paper's Table II (and Table III with the obstacle column).

    Args:
        summary_or_results: The output of :func:`summarize`, or trial records (then summarised
            with the defaults).
        path_length_decimals: Decimals of the path-length column (0 for px; 2 for rad).
        a2s_decimals: Decimals of the A2S column.
        time_decimals: Decimals of the planning-time column.
        include_obstacle: Show the obstacle column; default: when it takes several values.
        include_domain: Show the domain column; default: when it takes several values.

    Returns:
        ``(table, markdown)``: a DataFrame of display strings with the columns [domain,]
        [obstacle,] sampling, IP method, success %, path length, A2S (DTW), A2F %, time s (mean
        ± std over the evaluated trials), rows in the paper's order; and the same as a Markdown
        table.
    """
    summary = summary_or_results
    if not (isinstance(summary, pd.DataFrame) and "success_rate" in summary.columns):
        summary = summarize(summary_or_results)
    for col in GROUP_COLUMNS:
        if col not in summary.columns:
            summary = summary.assign(**{col: TrialMetrics().to_record()[col]})
    if include_obstacle is None:
        include_obstacle = summary["obstacle"].nunique(dropna=False) > 1
    if include_domain is None:
        include_domain = summary["domain"].nunique(dropna=False) > 1
    order_cols = ["domain", "obstacle", "sampling", "ip_method"]
    ordered = sorted(summary.to_dict("records"),
                     key=lambda r: tuple(_order_key(c, r[c]) for c in order_cols))
    rows = []
    for r in ordered:
        row: dict[str, str] = {}
        if include_domain:
            row["domain"] = str(r["domain"])
        if include_obstacle:
            row["obstacle"] = obstacle_label(r["obstacle"])
        row["sampling"] = str(r["sampling"])
        row["IP method"] = str(r["ip_method"])
        row["success %"] = _success_pct(r["success_rate"])
        row["path length"] = _pm(r["path_length_mean"], r["path_length_std"],
                                 path_length_decimals)
        row["A2S (DTW)"] = _pm(r["a2s_mean"], r["a2s_std"], a2s_decimals)
        a2f_mean = r["a2f_mean"]
        row["A2F %"] = _fmt(100.0 * a2f_mean, 1) if not math.isnan(a2f_mean) else "-"
        row["time s"] = _pm(r["planning_time_s_mean"], r["planning_time_s_std"], time_decimals)
        rows.append(row)
    columns = ([c for c in ("domain", "obstacle") if (c == "domain" and include_domain)
                or (c == "obstacle" and include_obstacle)]
               + ["sampling", "IP method", "success %", "path length", "A2S (DTW)", "A2F %",
                  "time s"])
    table = pd.DataFrame(rows, columns=columns)
    return table, to_markdown(table)


def obstacle_label(value: Any) -> str:
    """"yes" / "no" for the obstacle condition, stored as text ("yes", "no") or a bool."""
    if isinstance(value, str):
        text = value.strip().lower()
        if text in ("yes", "true", "1"):
            return "yes"
        if text in ("no", "false", "0", ""):
            return "no"
        return value
    return "yes" if bool(value) else "no"


def to_markdown(table: pd.DataFrame) -> str:
    """A DataFrame -> a GitHub-flavoured Markdown table (no ``tabulate`` needed)."""
    def cell(v: Any) -> str:
        return str(v).replace("|", "\\|").replace("\n", " ")

    header = "| " + " | ".join(cell(c) for c in table.columns) + " |"
    rule = "|" + "|".join("---" for _ in table.columns) + "|"
    body = ["| " + " | ".join(cell(v) for v in row) + " |"
            for row in table.itertuples(index=False, name=None)]
    return "\n".join([header, rule, *body]) + "\n"
