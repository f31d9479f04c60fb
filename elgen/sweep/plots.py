"""Summary plots of a sweep table: metrics against one varied key, a convergence map over two."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402


def _save(fig, path: Path) -> Path:
    tmp = path.with_name(f".{path.stem}.tmp.png")
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    tmp.replace(path)
    return path


def sweep_plots(df: pd.DataFrame, axes: list[str], out: Path) -> list[Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ok = df[df["status"].isin(["ok", "diverged", "zeno_suspected", "step_limit", "event_limit"])]
    paths: list[Path] = []
    if ok.empty:
        return paths
    if len(axes) == 1:
        key = axes[0]
        g = ok.groupby(key)
        fig, ax = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
        ax[0].plot(g["events_total"].mean().index, g["events_total"].mean().values, "o-")
        ax[0].set_ylabel("total events")
        ax[1].semilogy(g["min_inter_event_time"].min().index, g["min_inter_event_time"].min().values, "o-")
        ax[1].set_ylabel("min inter-event time [s]")
        ax[2].semilogy(g["max_position_error"].max().index, g["max_position_error"].max().values, "o-")
        ax[2].set_ylabel("final max |q_i - q_0|")
        ax[2].set_xlabel(key)
        for a in ax:
            a.grid(True, alpha=0.3)
        paths.append(_save(fig, out / "metrics_vs_parameter.png"))
    elif len(axes) >= 2:
        kx, ky = axes[0], axes[1]
        piv = ok.pivot_table(index=ky, columns=kx, values="max_position_error", aggfunc="max")
        conv = ok.pivot_table(index=ky, columns=kx, values="converged", aggfunc="mean")
        fig, ax = plt.subplots(1, 2, figsize=(12, 5))
        im = ax[0].imshow(np.log10(piv.values.astype(float) + 1e-16), origin="lower", aspect="auto",
                          extent=_extent(piv))
        fig.colorbar(im, ax=ax[0], label="log10 final max |q_i - q_0|")
        im2 = ax[1].imshow(conv.values.astype(float), origin="lower", aspect="auto", extent=_extent(conv),
                           vmin=0, vmax=1, cmap="RdYlGn")
        fig.colorbar(im2, ax=ax[1], label="fraction converged")
        for a in ax:
            a.set_xlabel(kx)
            a.set_ylabel(ky)
        paths.append(_save(fig, out / "convergence_map.png"))
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    ax[0].hist(ok["events_total"].dropna().astype(float), bins=30)
    ax[0].set_xlabel("total events")
    ax[0].set_ylabel("samples")
    ax[1].hist(np.log10(ok["max_position_error"].dropna().astype(float) + 1e-16), bins=30)
    ax[1].set_xlabel("log10 final max |q_i - q_0|")
    paths.append(_save(fig, out / "distributions.png"))
    return paths


def _extent(piv: pd.DataFrame):
    xs, ys = np.asarray(piv.columns, float), np.asarray(piv.index, float)
    dx = (xs[1] - xs[0]) / 2 if len(xs) > 1 else 0.5
    dy = (ys[1] - ys[0]) / 2 if len(ys) > 1 else 0.5
    return [xs[0] - dx, xs[-1] + dx, ys[0] - dy, ys[-1] + dy]
