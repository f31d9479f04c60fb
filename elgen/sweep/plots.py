"""Summary plots of a sweep table: metrics against one varied key, maps over two (convergence map)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure     # no pyplot: the caller's matplotlib backend is left alone

from .store import simulated


def _subplots(rows: int, cols: int, **kw):
    fig = Figure(figsize=kw.pop("figsize"), layout="constrained")
    return fig, fig.subplots(rows, cols, **kw)


def _save(fig, path: Path) -> Path:
    tmp = path.with_name(f".{path.stem}.tmp.png")
    fig.savefig(tmp, dpi=110)
    tmp.replace(path)
    return path


def grid_maps(df: pd.DataFrame, kx: str, ky: str) -> dict[str, pd.DataFrame]:
    """Per (ky, kx) grid cell, over the samples there: mean total events, largest final position error,
    fraction converged (of all samples of the cell, invalid ones counting as not converged)."""
    sim = simulated(df)
    return {"events": sim.pivot_table(index=ky, columns=kx, values="events_total", aggfunc="mean"),
            "error": sim.pivot_table(index=ky, columns=kx, values="max_position_error", aggfunc="max"),
            "converged": df.assign(converged=df["converged"].astype(float))
                           .pivot_table(index=ky, columns=kx, values="converged", aggfunc="mean")}


def _fmt(v) -> str:
    return f"{v:.3g}" if isinstance(v, (float, np.floating)) else str(v)


def _heat(fig, ax, piv: pd.DataFrame, label: str, **kw) -> None:
    im = ax.imshow(piv.values.astype(float), origin="lower", aspect="auto", **kw)
    ax.set_xticks(range(len(piv.columns)), [_fmt(v) for v in piv.columns], rotation=45, ha="right")
    ax.set_yticks(range(len(piv.index)), [_fmt(v) for v in piv.index])
    fig.colorbar(im, ax=ax, label=label)


def sweep_plots(df: pd.DataFrame, axes: list[str], out: Path) -> list[Path]:
    """PNG files in ``out``: metrics_vs_<key>.png (one varied key), convergence_map.png (two or more:
    the first two, aggregated over the rest), distributions.png (always)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sim = simulated(df)
    paths: list[Path] = []
    if sim.empty:
        return paths
    if len(axes) == 1:
        key = axes[0]
        x = sim[key]
        g = sim.groupby(key)
        conv = df.assign(converged=df["converged"].astype(float)).groupby(key)["converged"].mean()
        fig, ax = _subplots(4, 1, figsize=(7, 10), sharex=True)
        for a, col, agg, label, ylabel in (
                (ax[0], "events_total", "mean", "mean", "total events (t > 0)"),
                (ax[1], "min_inter_event_time", "min", "smallest", "min inter-event time [s]"),
                (ax[2], "max_position_error", "max", "largest", "final max ||q_i - q_0||")):
            a.plot(x, sim[col], ".", alpha=0.4, label="samples")
            line = g[col].agg(agg)
            a.plot(line.index, line.values, "o-", label=label)
            a.set_ylabel(ylabel)
            a.legend(fontsize="small")
        ax[1].set_yscale("log")
        ax[2].set_yscale("log")
        ax[3].plot(conv.index, conv.values, "o-")
        ax[3].set_ylim(-0.05, 1.05)
        ax[3].set_ylabel("fraction converged")
        ax[3].set_xlabel(key)
        for a in ax:
            a.grid(True, alpha=0.3)
        paths.append(_save(fig, out / f"metrics_vs_{_safe(key)}.png"))
    elif len(axes) >= 2:
        kx, ky = axes[0], axes[1]
        maps = grid_maps(df, kx, ky)
        fig, ax = _subplots(1, 3, figsize=(18, 5))
        _heat(fig, ax[0], maps["events"], "mean total events")
        _heat(fig, ax[1], np.log10(maps["error"].astype(float) + 1e-16), "log10 final max ||q_i - q_0||")
        _heat(fig, ax[2], maps["converged"], "fraction converged", vmin=0, vmax=1, cmap="RdYlGn")
        for a in ax:
            a.set_xlabel(kx)
            a.set_ylabel(ky)
        if len(axes) > 2:
            fig.suptitle(f"aggregated over {', '.join(axes[2:])}")
        paths.append(_save(fig, out / "convergence_map.png"))
    fig, ax = _subplots(1, 2, figsize=(11, 4))
    ax[0].hist(sim["events_total"].dropna().astype(float), bins=30)
    ax[0].set_xlabel("total events (t > 0)")
    ax[0].set_ylabel("samples")
    ax[1].hist(np.log10(sim["max_position_error"].dropna().astype(float) + 1e-16), bins=30)
    ax[1].set_xlabel("log10 final max ||q_i - q_0||")
    paths.append(_save(fig, out / "distributions.png"))
    return paths


def _safe(key: str) -> str:
    return "".join(c if c.isalnum() or c in "._-" else "_" for c in key)
