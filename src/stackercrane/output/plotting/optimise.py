"""Figures of design optimisations and global sensitivity analyses.

:func:`plot_optimisation` takes the history (or Pareto front) dataset of
:mod:`stackercrane.studies.optimise`, :func:`plot_sobol` and
:func:`plot_morris` the dataset of :mod:`stackercrane.studies.sensitivity`;
each returns a Figure.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...core.validation import ParameterError
from . import new_figure

if TYPE_CHECKING:
    import xarray as xr
    from matplotlib.figure import Figure

__all__ = ["plot_morris", "plot_optimisation", "plot_pareto", "plot_sobol"]


def _label(da: xr.DataArray) -> str:
    text = str(da.attrs.get("quantity") or da.attrs.get("long_name") or da.name)
    units = str(da.attrs.get("units", ""))
    return f"{text} [{units}]" if units and units != "1" else text


def _objectives(ds: xr.Dataset) -> list[str]:
    return [str(k) for k in ds.data_vars if str(k).startswith("objective_")]


def plot_optimisation(history: xr.Dataset) -> Figure:
    """The objective and the worst constraint margins over the evaluations.

    Parameters
    ----------
    history : xarray.Dataset
        :attr:`~stackercrane.studies.optimise.OptimiseResult.history`.
    """
    if "evaluation" not in history.dims:
        raise ParameterError("history", "must be the history of an optimisation (evaluation)")
    objectives = _objectives(history)
    constraints = [str(k) for k in history.data_vars if str(k).startswith("constraint_")]
    rows = 1 + len(constraints)
    fig, axes = new_figure(rows, 1, width=8.0, height=2.4 + 1.8 * rows, sharex=True)
    n = np.arange(history.sizes["evaluation"])
    feasible = history["feasible"].values.astype(bool)
    ax = axes[0, 0]
    f = history[objectives[0]]
    ax.plot(n, f.values, color="0.7", lw=0.8)
    ax.plot(n[~feasible], f.values[~feasible], "x", color="tab:red", label="infeasible")
    ax.plot(n[feasible], f.values[feasible], "o", ms=3, color="tab:blue", label="feasible")
    if feasible.any():
        sense = str(f.attrs.get("long_name", "")).startswith("maximise")
        best = np.where(feasible, f.values, -np.inf if sense else np.inf)
        running = np.maximum.accumulate(best) if sense else np.minimum.accumulate(best)
        ax.plot(
            n,
            np.where(np.isfinite(running), running, np.nan),
            "-",
            color="k",
            lw=1.2,
            label="best feasible so far",
        )
    ax.set_ylabel(_label(f))
    ax.legend(fontsize="small")
    ax.grid(True, alpha=0.3)
    for k, name in enumerate(constraints, start=1):
        c = history[name]
        ax = axes[k, 0]
        ax.plot(n, c.values, ".-", lw=0.6, ms=3)
        ax.axhline(float(c.attrs["bound"]), color="tab:red", lw=1.0, ls="--", label="bound")
        ax.set_ylabel(_label(c), fontsize="small")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    axes[-1, 0].set_xlabel("evaluation (batches in order)")
    fig.suptitle(str(history.attrs.get("title", "")), fontsize="medium")
    return fig


def plot_pareto(history: xr.Dataset, front: xr.Dataset) -> Figure:
    """Every evaluated design and the Pareto front in the first two objectives."""
    objectives = _objectives(front)
    if len(objectives) < 2:
        raise ParameterError("front", "needs two objectives")
    a, b = objectives[:2]
    fig, axes = new_figure(width=7.0, height=5.0)
    ax = axes[0, 0]
    feasible = history["feasible"].values.astype(bool)
    ax.plot(
        history[a].values[~feasible],
        history[b].values[~feasible],
        "x",
        color="0.75",
        ms=4,
        label="infeasible",
    )
    ax.plot(
        history[a].values[feasible],
        history[b].values[feasible],
        ".",
        color="tab:blue",
        ms=4,
        alpha=0.5,
        label="feasible",
    )
    ax.plot(front[a].values, front[b].values, "o-", color="k", ms=4, label="Pareto front")
    ax.set_xlabel(_label(front[a]))
    ax.set_ylabel(_label(front[b]))
    ax.legend(fontsize="small")
    ax.grid(True, alpha=0.3)
    return fig


def plot_sobol(ds: xr.Dataset) -> Figure:
    """First- and total-order Sobol indices with their confidence intervals, per output."""
    if "first_order" not in ds:
        raise ParameterError("dataset", "must hold Sobol indices (method = sobol)")
    outputs = [str(o) for o in ds["output"].values]
    params = [str(p) for p in ds["parameter"].values]
    fig, axes = new_figure(len(outputs), 1, width=8.0, height=1.0 + 2.0 * len(outputs))
    x = np.arange(len(params))
    for i, name in enumerate(outputs):
        ax = axes[i, 0]
        for k, (var, label) in enumerate(
            (("first_order", "first order S_i"), ("total_order", "total order S_Ti"))
        ):
            ax.bar(
                x + (k - 0.5) * 0.38,
                ds[var].values[i],
                0.38,
                yerr=ds[f"{var}_conf"].values[i],
                capsize=3,
                label=label,
            )
        ax.set_ylim(min(-0.05, float(np.nanmin(ds["first_order"].values[i], initial=0.0))), 1.05)
        ax.set_xticks(x, params, fontsize="small")
        ax.set_ylabel(name, fontsize="small")
        ax.axhline(0.0, color="k", lw=0.6)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0, 0].legend(fontsize="small")
    conf = ds.attrs.get("confidence", 0.95)
    axes[0, 0].set_title(f"Sobol indices, {conf:g} bootstrap intervals", fontsize="medium")
    return fig


def plot_morris(
    ds: xr.Dataset, outputs: list[str] | None = None, titles: dict[str, str] | None = None
) -> Figure:
    """Morris screening: mu* against sigma for every input, one panel per output.

    Inputs whose points lie within 4 % of the axes' spans of each other share
    one label (e.g. the inputs that do not matter, at the origin).

    Parameters
    ----------
    ds : xarray.Dataset
        The dataset of a Morris analysis.
    outputs : list of str, optional
        The outputs to show (default every output with an index).
    titles : dict, optional
        A panel title per output name (default the output's name).
    """
    if "mu_star" not in ds:
        raise ParameterError("dataset", "must hold Morris indices (method = morris)")
    if outputs is None:
        finite = np.isfinite(ds["mu_star"].values).any(axis=1)
        outputs = [str(o) for o, ok in zip(ds["output"].values, finite, strict=True) if ok]
    known = [str(o) for o in ds["output"].values]
    for o in outputs:
        if o not in known:
            raise ParameterError(
                "outputs", f"must be outputs of the dataset ({', '.join(known)})", o
            )
    ds = ds.sel(output=outputs)
    params = [str(p) for p in ds["parameter"].values]
    cols = min(3, len(outputs))
    rows = -(-len(outputs) // cols)
    fig, axes = new_figure(rows, cols, width=4.0 * cols, height=3.4 * rows)
    for i, name in enumerate(outputs):
        ax = axes[i // cols, i % cols]
        mu, sd = ds["mu_star"].values[i], ds["sigma"].values[i]
        ax.errorbar(mu, sd, xerr=ds["mu_star_conf"].values[i], fmt="o", ms=4, capsize=2)
        groups = _label_groups(params, mu, sd)
        span_y = float(np.ptp([g[0][1] for g in groups])) if groups else 0.0
        placed: list[tuple[float, float]] = []
        for (xm, ys), names in sorted(groups, key=lambda g: -g[0][1]):
            # a label just below another one's point goes under its own point
            crowded = any(abs(ys - py) <= 0.06 * span_y and xm < px for px, py in placed)
            ax.annotate(
                "\n".join(names),
                (xm, ys),
                fontsize="x-small",
                xytext=(3, -9 if crowded else 3),
                textcoords="offset points",
            )
            placed.append((xm, ys))
        unit = str(ds["output_units"].values[i])
        ax.set_xlabel(f"mu* [{unit}]" if unit != "1" else "mu*", fontsize="small")
        ax.set_ylabel("sigma", fontsize="small")
        ax.set_title((titles or {}).get(name, name), fontsize="small")
        ax.grid(True, alpha=0.3)
    for j in range(len(outputs), rows * cols):
        axes[j // cols, j % cols].set_visible(False)
    return fig


def _label_groups(
    names: list[str], x: np.ndarray, y: np.ndarray, near: float = 0.04
) -> list[tuple[tuple[float, float], list[str]]]:
    """Finite points grouped where they lie within ``near`` of the spans of x and y."""
    ok = np.isfinite(x) & np.isfinite(y)
    if not ok.any():
        return []
    sx = float(np.ptp(x[ok])) or 1.0
    sy = float(np.ptp(y[ok])) or 1.0
    groups: list[tuple[tuple[float, float], list[str]]] = []
    for name, xi, yi in zip(names, x, y, strict=True):
        if not (np.isfinite(xi) and np.isfinite(yi)):
            continue
        for (gx, gy), members in groups:
            if abs(xi - gx) <= near * sx and abs(yi - gy) <= near * sy:
                members.append(name)
                break
        else:
            groups.append(((float(xi), float(yi)), [name]))
    return groups
