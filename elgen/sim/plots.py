"""Figures of a run in the style of the paper's Fig. controller_1/2/3: coordinates, velocities, μ_i
(variable gain), Θ̂_i (adaptive) and the event raster per agent. Matplotlib with the Agg backend."""
from __future__ import annotations

from pathlib import Path

import numpy as np

MAX_AGENTS = 50      # curves drawn per panel (large networks: the first 50 followers)


def _figure(rows: int):
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(rows, 1, figsize=(9, 2.3 * rows + 0.6), sharex=True, squeeze=False)
    return plt, fig, axes[:, 0]


def _agents(res) -> range:
    return range(min(res.n, MAX_AGENTS))


def _title(res) -> str:
    s = res.summary
    shown = "" if res.n <= MAX_AGENTS else f" (first {MAX_AGENTS} of {res.n} followers shown)"
    return (f"{s.get('spec')}: {s.get('controller')} / {s.get('trigger')} trigger, {s.get('method')}, "
            f"status {s.get('status')}{shown}")


def coordinate_panels(res, axes, values, label, leader=None):
    """One panel per coordinate c (``axes[c]``, as many as given): ``values[:, i, c]`` of each follower shown
    (label "agent i"), the leader's ``leader[c]`` dashed if given; y label ``label.format(coordinate name)``."""
    names = res.layout.get("coordinates", [f"q{c + 1}" for c in range(res.dof)])
    for c, ax in enumerate(axes):
        for i in _agents(res):
            ax.plot(res.t, values[:, i, c], lw=0.9, label=f"agent {i + 1}")
        if leader is not None:
            ax.axhline(leader[c], color="k", ls="--", lw=1.0, label="leader")
        ax.set_ylabel(label.format(names[c]))
        ax.grid(alpha=0.3)


def event_panel(res, ax):
    """The event raster: one row of event times per follower shown (agent 1 at the bottom)."""
    times = res.events
    shown = list(_agents(res))
    ax.eventplot([times[i] for i in shown], lineoffsets=[i + 1 for i in shown], linelengths=0.7, linewidths=0.6,
                 colors="C0")
    ax.set_ylabel("agent")
    ax.set_ylim(0.3, len(shown) + 0.7)
    ax.set_yticks([i + 1 for i in shown] if len(shown) <= 12 else np.linspace(1, len(shown), 6).round())
    ax.grid(alpha=0.3, axis="x")


def save_plots(res, folder: Path) -> list[Path]:
    folder = Path(folder)
    plt, written = None, []

    def save(fig, name):
        fig.axes[-1].set_xlabel("t (s)")
        fig.suptitle(_title(res), fontsize=9)
        fig.tight_layout()
        fig.savefig(folder / name, dpi=110)
        plt.close(fig)
        written.append(folder / name)

    p = res.dof
    plt, fig, axes = _figure(p)
    coordinate_panels(res, axes, res.q, "{}", res.q0)
    if res.n <= 12:
        axes[0].legend(fontsize=7, ncol=4, loc="upper right")
    save(fig, "coordinates.png")

    plt, fig, axes = _figure(p)
    coordinate_panels(res, axes, res.dq, "d{}/dt")
    save(fig, "velocities.png")

    if res.mu is not None:
        plt, fig, axes = _figure(1)
        for i in _agents(res):
            axes[0].plot(res.t, res.mu[:, i], lw=0.9, label=f"agent {i + 1}")
        axes[0].set_ylabel("mu_i")
        axes[0].grid(alpha=0.3)
        save(fig, "mu.png")
    if res.theta_hat is not None:
        names = res.layout.get("theta", [])
        r = res.theta_hat.shape[2]
        plt, fig, axes = _figure(r)
        for c, ax in enumerate(axes):
            for i in _agents(res):
                ax.plot(res.t, res.theta_hat[:, i, c], lw=0.9)
            ax.set_ylabel(f"hat {names[c] if c < len(names) else c + 1}")
            ax.grid(alpha=0.3)
        save(fig, "theta_hat.png")

    plt, fig, axes = _figure(1)
    event_panel(res, axes[0])
    save(fig, "events.png")

    # the paper's figure layout: coordinates, velocities, (mu), events, top to bottom
    rows = 2 * p + (1 if res.mu is not None else 0) + 1
    plt, fig, axes = _figure(rows)
    coordinate_panels(res, axes[:p], res.q, "{}", res.q0)
    coordinate_panels(res, axes[p:2 * p], res.dq, "d{}/dt")
    if res.mu is not None:
        for i in _agents(res):
            axes[2 * p].plot(res.t, res.mu[:, i], lw=0.9)
        axes[2 * p].set_ylabel("mu_i")
        axes[2 * p].grid(alpha=0.3)
    event_panel(res, axes[-1])
    save(fig, "overview.png")
    return written
