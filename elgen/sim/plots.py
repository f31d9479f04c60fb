"""Figures of a run. Small networks (at most SMALL_FOLLOWERS followers with at most SMALL_COORDINATES
coordinates, as in the paper's simulations) get the layout of the paper's Fig. controller_1/2/3 as their
overview: coordinates with the leader, velocities, μ_i (variable gain), the event raster, with a legend
naming the followers. Larger ones get the network-level picture instead: max/median/min over followers
of ‖q_i − q_0‖ and ‖q̇_i‖ (log scale), μ_i, the event rate over time and the inter-event-time
distribution, naming the follower that is furthest behind and the one with the shortest interval. The
per-coordinate traces stay available (``save_plots(..., which="all")``, ``SimResult.plot(kind=...)``).

Follower groups (``layout["groups"]``: one group name per follower, when a spec has them) colour the
traces and get their own median curves. Matplotlib's object API only (``matplotlib.figure.Figure``, the
Agg canvas when saved): no pyplot, the caller's backend is left alone.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

SMALL_FOLLOWERS = 6      # above this, or above SMALL_COORDINATES, the overview is the network-level picture
SMALL_COORDINATES = 3
LEGEND_FOLLOWERS = 12    # up to this many followers, one legend entry each; above, a colour bar or groups
MAX_TRACES = 100         # per-coordinate panels of larger networks: this many followers drawn, spread over
                         # the indices, on the shaded range over all of them
MAX_POINTS = 4000        # samples drawn per curve (the statistics use every sample)
DPI = 110

KINDS = ("overview", "network", "traces", "coordinates", "velocities", "mu", "theta_hat", "events")
WHICH = ("auto", "overview", "all", "none")


# -- who is who ------------------------------------------------------------------------------------
def groups(res) -> list[str] | None:
    """One group name per follower from ``layout["groups"]``, or None."""
    g = res.layout.get("groups") if isinstance(res.layout, dict) else None
    if isinstance(g, (list, tuple)) and len(g) == res.n and len(set(map(str, g))) > 0:
        return [str(x) for x in g]
    return None


def follower_labels(res) -> list[str]:
    g = groups(res)
    return [f"agent {i + 1}" + (f" ({g[i]})" if g else "") for i in range(res.n)]


def _group_order(g: list[str]) -> list[str]:
    return list(dict.fromkeys(g))


def colours(res) -> list:
    """A colour per follower: by group when there are groups, distinct ones up to 10 followers, else a
    colour map over the follower index (see :func:`_index_colourbar`)."""
    from matplotlib import colormaps
    g = groups(res)
    if g:
        order = _group_order(g)
        return [f"C{order.index(x) % 10}" for x in g]
    if res.n <= 10:
        return [f"C{i}" for i in range(res.n)]
    cmap = colormaps["viridis"]
    return [cmap(i / max(res.n - 1, 1)) for i in range(res.n)]


def network_view(res) -> bool:
    """Whether the default overview is the network-level picture (large network or many coordinates)."""
    return res.n > SMALL_FOLLOWERS or res.dof > SMALL_COORDINATES


def _shown(res) -> np.ndarray:
    """Followers drawn in per-follower panels: all, or MAX_TRACES spread over the indices."""
    if res.n <= MAX_TRACES:
        return np.arange(res.n)
    return np.unique(np.linspace(0, res.n - 1, MAX_TRACES).round().astype(int))


def _stride(res) -> slice:
    return slice(None, None, max(1, int(np.ceil(len(res.t) / MAX_POINTS))))


# -- figure plumbing --------------------------------------------------------------------------------
# Margins of the stacked-panel figures, in inches. Fixed margins instead of constrained layout: the panels
# of these figures have short labels, and the layout solver took about half of each figure's drawing time.
MARGIN_LEFT, MARGIN_RIGHT, MARGIN_TOP, MARGIN_BOTTOM, PANEL_GAP = 0.85, 0.2, 0.45, 0.5, 0.3


def _figure(rows: int, height: float = 2.1, width: float = 9.5):
    from matplotlib.figure import Figure
    total = height * rows + 0.9
    fig = Figure(figsize=(width, total))
    panel = (total - MARGIN_TOP - MARGIN_BOTTOM - PANEL_GAP * (rows - 1)) / rows
    fig.subplots_adjust(left=MARGIN_LEFT / width, right=1 - MARGIN_RIGHT / width, top=1 - MARGIN_TOP / total,
                        bottom=MARGIN_BOTTOM / total, hspace=PANEL_GAP / panel)
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    return fig, axes


def _title(res, extra: str = "") -> str:
    s = res.summary
    ev = s.get("events", {}).get("total")
    return (f"{s.get('spec')}: {s.get('controller')} / {s.get('trigger')} trigger, {s.get('method')}, "
            f"{res.n} followers × {res.dof} coordinates, {ev} events, status {s.get('status')}{extra}")


def _finish(fig, res, axes, extra: str = ""):
    axes[-1].set_xlabel(axes[-1].get_xlabel() or "t (s)")
    fig.suptitle(_title(res, extra), fontsize=9)
    return fig


def save_figure(fig, path: Path) -> Path:
    """PNG through the Agg canvas, written to a temporary name and renamed into place."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}.png")
    fig.savefig(tmp, dpi=DPI)
    os.replace(tmp, path)
    return path


def _legend_or_colourbar(res, fig, axes, ax_legend=None, leader=True) -> None:
    """Name the followers: a legend per follower (few), per group (groups), else a colour bar of the index."""
    g = groups(res)
    ax = ax_legend if ax_legend is not None else axes[0]
    if g and res.n > LEGEND_FOLLOWERS:
        from matplotlib.lines import Line2D
        order = _group_order(g)
        handles = [Line2D([], [], color=f"C{k % 10}", lw=1.5,
                          label=f"{name} ({g.count(name)} followers)") for k, name in enumerate(order)]
        if leader:
            handles.append(Line2D([], [], color="k", ls="--", lw=1.0, label="leader"))
        ax.legend(handles=handles, fontsize=7, ncol=min(len(handles), 4), loc="upper right")
    elif res.n <= LEGEND_FOLLOWERS:
        ax.legend(fontsize=7, ncol=min(res.n + 1, 7), loc="upper right")
    else:
        _index_colourbar(res, fig, axes)
        handles, labels = ax.get_legend_handles_labels()
        rest = [(h, lab) for h, lab in zip(handles, labels) if not lab.startswith("agent ")]
        if rest:
            ax.legend(*zip(*rest), fontsize=7, loc="upper right")


def _index_colourbar(res, fig, axes) -> None:
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    sm = ScalarMappable(norm=Normalize(1, res.n), cmap=colormaps["viridis"])
    fig.colorbar(sm, ax=list(axes), label="follower", shrink=0.9, aspect=40, pad=0.01)


# -- per-coordinate panels (the paper's layout) -----------------------------------------------------
def coordinate_panels(res, axes, values, label, leader=None):
    """One panel per coordinate c (``axes[c]``, as many as given): ``values[:, i, c]`` of each follower
    shown (label "agent i", with its group if any), the leader's ``leader[c]`` dashed if given; y label
    ``label.format(coordinate name)``. Above MAX_TRACES followers, a spread of them on the shaded range
    over all followers."""
    names = res.layout.get("coordinates", [f"q{c + 1}" for c in range(res.dof)])
    labels, cols, st = follower_labels(res), colours(res), _stride(res)
    shown = _shown(res)
    lw = 0.9 if res.n <= LEGEND_FOLLOWERS else 0.6
    alpha = 1.0 if res.n <= LEGEND_FOLLOWERS else 0.7
    t = res.t[st]
    for c, ax in enumerate(axes):
        v = values[st, :, c]
        if len(shown) < res.n:
            ax.fill_between(t, v.min(axis=1), v.max(axis=1), color="0.85", lw=0, label="range, all followers")
        for i in shown:
            ax.plot(t, v[:, i], lw=lw, alpha=alpha, color=cols[i], label=labels[i])
        if leader is not None:
            ax.axhline(leader[c], color="k", ls="--", lw=1.0, label="leader")
        ax.set_ylabel(label.format(names[c]))
        ax.grid(alpha=0.3)


def event_panel(res, ax):
    """The event raster: one row of event times per follower shown (agent 1 at the bottom)."""
    times = res.events
    shown = list(_shown(res))
    cols = colours(res)
    ax.eventplot([times[i] for i in shown], lineoffsets=[i + 1 for i in shown],
                 linelengths=0.7 if len(shown) == res.n else 0.7 * res.n / len(shown), linewidths=0.6,
                 colors=[cols[i] if groups(res) or res.n > 10 else "C0" for i in shown])
    ax.set_ylabel("agent")
    ax.set_ylim(0.3, res.n + 0.7)
    ax.set_yticks([i + 1 for i in shown] if res.n <= 12 else np.linspace(1, res.n, 6).round())
    ax.grid(alpha=0.3, axis="x")


def _mu_panel(res, ax):
    cols, labels, st = colours(res), follower_labels(res), _stride(res)
    for i in _shown(res):
        ax.plot(res.t[st], res.mu[st, i], lw=0.9, color=cols[i], label=labels[i])
    ax.set_ylabel("mu_i")
    ax.grid(alpha=0.3)


def coordinates_figure(res, velocities: bool = False):
    fig, axes = _figure(res.dof)
    if velocities:
        coordinate_panels(res, axes, res.dq, "d{}/dt")
    else:
        coordinate_panels(res, axes, res.q, "{}", res.q0)
    _legend_or_colourbar(res, fig, axes, leader=not velocities)
    return _finish(fig, res, axes, _subset_note(res))


def mu_figure(res):
    fig, axes = _figure(1, height=2.6)
    _mu_panel(res, axes[0])
    _legend_or_colourbar(res, fig, axes, leader=False)
    return _finish(fig, res, axes, _subset_note(res))


def theta_hat_figure(res):
    names = res.layout.get("theta", [])
    r = res.theta_hat.shape[2]
    fig, axes = _figure(r)
    cols, labels, st = colours(res), follower_labels(res), _stride(res)
    for c, ax in enumerate(axes):
        for i in _shown(res):
            ax.plot(res.t[st], res.theta_hat[st, i, c], lw=0.9, color=cols[i], label=labels[i])
        ax.set_ylabel(f"hat {names[c] if c < len(names) else c + 1}")
        ax.grid(alpha=0.3)
    _legend_or_colourbar(res, fig, axes, leader=False)
    return _finish(fig, res, axes, _subset_note(res))


def events_figure(res):
    fig, axes = _figure(1, height=min(2.6 + 0.12 * min(res.n, 40), 7.5))
    event_panel(res, axes[0])
    return _finish(fig, res, axes, _subset_note(res))


def traces_figure(res):
    """The paper's layout: coordinates, velocities, (μ_i), events, top to bottom."""
    p = res.dof
    rows = 2 * p + (1 if res.mu is not None else 0) + 1
    fig, axes = _figure(rows)
    coordinate_panels(res, axes[:p], res.q, "{}", res.q0)
    coordinate_panels(res, axes[p:2 * p], res.dq, "d{}/dt")
    if res.mu is not None:
        _mu_panel(res, axes[2 * p])
    event_panel(res, axes[-1])
    _legend_or_colourbar(res, fig, axes)
    return _finish(fig, res, axes, _subset_note(res))


def _subset_note(res) -> str:
    k = len(_shown(res))
    return "" if k == res.n else f" ({k} of {res.n} followers drawn)"


# -- the network-level picture ----------------------------------------------------------------------
def inter_event_times(res) -> tuple[np.ndarray, np.ndarray]:
    """(intervals, follower index of each): t_{k+1}^i − t_k^i over all followers, t_0^i = 0 included."""
    a, t = np.asarray(res.events_agent), np.asarray(res.events_time, float)
    order = np.lexsort((t, a))
    a, t = a[order], t[order]
    same = a[1:] == a[:-1]
    return np.diff(t)[same], a[1:][same]


def event_rate(res, points: int = 400, window: float | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """(times (points,), events per second of each follower (n, points), window): the events at t > 0
    counted in a sliding window (default 5 % of the horizon, widened to whole bins) centred on each time,
    shortened at the ends; the rate is the count over the window's actual width."""
    a, t = np.asarray(res.events_agent), np.asarray(res.events_time, float)
    keep = t > 0
    t_end = float(res.t[-1]) if len(res.t) and res.t[-1] > 0 else 1.0
    window = float(window or t_end / 20)
    edges = np.linspace(0.0, t_end, points + 1)
    counts, _, _ = np.histogram2d(a[keep], t[keep], bins=[np.arange(res.n + 1) - 0.5, edges])
    cum = np.concatenate([np.zeros((res.n, 1)), np.cumsum(counts, axis=1)], axis=1)
    mid = 0.5 * (edges[1:] + edges[:-1])
    lo = np.searchsorted(edges, np.clip(mid - window / 2, 0, t_end), side="right") - 1   # window snapped
    hi = np.searchsorted(edges, np.clip(mid + window / 2, 0, t_end), side="left")        # outwards to bins
    lo, hi = np.clip(lo, 0, points - 1), np.clip(np.maximum(hi, lo + 1), 1, points)
    width = edges[hi] - edges[lo]
    return mid, (cum[:, hi] - cum[:, lo]) / width[None, :], window


def _positive(y: np.ndarray) -> np.ndarray:
    top = float(np.nanmax(y)) if y.size and np.isfinite(np.nanmax(y)) else 1.0
    return np.maximum(y, max(top * 1e-12, 1e-300))


def _spread_panel(res, ax, values: np.ndarray, ylabel: str, log: bool, tol: float | None = None):
    """values (N, n): per follower (labelled) when few, else the min–max band, median and max over followers
    (and the median per group), naming the follower that is largest at the end."""
    st = _stride(res)
    t, v = res.t[st], values[st]
    if log:
        v = _positive(v)
    g, labels, cols = groups(res), follower_labels(res), colours(res)
    if res.n <= SMALL_FOLLOWERS:
        for i in range(res.n):
            ax.plot(t, v[:, i], lw=0.8, color=cols[i], label=labels[i])
    else:
        worst = int(np.argmax(values[-1]))
        ax.fill_between(t, v.min(axis=1), v.max(axis=1), color="C0", alpha=0.18, lw=0, label="min–max")
        ax.plot(t, v.max(axis=1), color="C3", lw=1.0, label=f"max (at the end: agent {worst + 1}"
                + (f", {g[worst]}" if g else "") + ")")
        ax.plot(t, np.median(v, axis=1), color="k", lw=1.2, label="median")
        ax.plot(t, v.min(axis=1), color="C0", lw=0.8, label="min")
        if g:
            for k, name in enumerate(_group_order(g)):
                idx = [i for i in range(res.n) if g[i] == name]
                ax.plot(t, np.median(v[:, idx], axis=1), color=f"C{(k + 4) % 10}", lw=1.0, ls="-.",
                        label=f"median, {name}")
    if tol is not None and np.isfinite(tol) and tol > 0:
        ax.axhline(tol, color="0.4", ls=":", lw=1.0, label=f"consensus tolerance {tol:g}")
    if log:
        ax.set_yscale("log")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3, which="both" if log else "major")
    ax.legend(fontsize=7, ncol=3 if res.n > SMALL_FOLLOWERS else min(res.n + 1, 4), loc="best")


def network_figure(res):
    """The network-level overview (see the module docstring)."""
    from matplotlib.figure import Figure
    has_mu = res.mu is not None
    rows = 3 + int(has_mu)
    fig = Figure(figsize=(9.5, 2.3 * (rows + 1) + 0.9), layout="constrained")
    gs = fig.add_gridspec(rows + 1, 1)
    axes = [fig.add_subplot(gs[0])]
    for r in range(1, rows):
        axes.append(fig.add_subplot(gs[r], sharex=axes[0]))
    tol = res.summary.get("consensus_tol")
    err = np.linalg.norm(res.q - res.q0[None, None, :], axis=2)
    speed = np.linalg.norm(res.dq, axis=2)
    _spread_panel(res, axes[0], err, "||q_i - q_0||", True, tol)
    _spread_panel(res, axes[1], speed, "||dq_i/dt||", True, tol)
    if has_mu:
        _spread_panel(res, axes[2], res.mu, "mu_i", False)
    _rate_panel(res, axes[-1])
    axes[-1].set_xlabel("t (s)")
    for ax in axes[:-1]:
        ax.tick_params(labelbottom=False)
    _interval_panel(res, fig.add_subplot(gs[rows]))
    s = res.summary
    fin = s.get("final", {})
    extra = ""
    if fin:
        extra = (f"\nat t = {s.get('t_final'):g} s: max ||q_i - q_0|| = {fin.get('max_position_error'):.3g}, "
                 f"max ||dq_i|| = {fin.get('max_velocity'):.3g}, converged: {'yes' if s.get('converged') else 'no'}")
    fig.suptitle(_title(res) + extra, fontsize=9)
    return fig


def _rate_panel(res, ax):
    mid, rate, window = event_rate(res)
    g, labels, cols = groups(res), follower_labels(res), colours(res)
    if res.n <= SMALL_FOLLOWERS:
        for i in range(res.n):
            ax.plot(mid, rate[i], lw=1.0, color=cols[i], label=labels[i])
    else:
        busiest = int(np.argmax(rate.sum(axis=1)))
        ax.plot(mid, rate.max(axis=0), color="C3", lw=0.9,
                label=f"max over followers (most events: agent {busiest + 1}" + (f", {g[busiest]}" if g else "") + ")")
        ax.plot(mid, rate.mean(axis=0), color="k", lw=1.2, label="mean per follower")
        ax.plot(mid, rate.min(axis=0), color="C0", lw=0.8, label="min over followers")
        if g:
            for k, name in enumerate(_group_order(g)):
                idx = [i for i in range(res.n) if g[i] == name]
                ax.plot(mid, rate[idx].mean(axis=0), color=f"C{(k + 4) % 10}", lw=1.0, ls="-.",
                        label=f"mean, {name}")
    ax.set_ylabel(f"events/s per follower\n(t > 0, {window:.2g} s window)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=3 if res.n > SMALL_FOLLOWERS else min(res.n, 4), loc="best")


def _interval_panel(res, ax):
    iv, who = inter_event_times(res)
    iv_pos = iv[iv > 0]
    ax.set_xlabel("inter-event time t_{k+1} - t_k (s)")
    ax.set_ylabel("intervals")
    ax.grid(alpha=0.3, which="both")
    if iv_pos.size == 0:
        ax.text(0.5, 0.5, "no events after t = 0", transform=ax.transAxes, ha="center", va="center")
        return
    lo, hi = iv_pos.min(), iv_pos.max()
    edges = np.geomspace(lo, hi * 1.0001, 41) if hi > lo * 1.001 else np.array([lo * 0.9, lo * 1.1])
    g, labels, cols = groups(res), follower_labels(res), colours(res)
    if res.n <= SMALL_FOLLOWERS:
        for i in range(res.n):
            ax.hist(iv_pos[who[iv > 0] == i], bins=edges, histtype="step", color=cols[i], label=labels[i])
    elif g:
        for k, name in enumerate(_group_order(g)):
            sel = np.isin(who[iv > 0], [i for i in range(res.n) if g[i] == name])
            ax.hist(iv_pos[sel], bins=edges, histtype="step", lw=1.2, color=f"C{k % 10}", label=name)
    else:
        ax.hist(iv_pos, bins=edges, color="C0", alpha=0.7, label=f"all followers ({iv_pos.size} intervals)")
    k = int(np.argmin(iv))
    ax.axvline(iv[k], color="C3", ls="--", lw=1.0,
               label=f"shortest {iv[k]:.3g} s (agent {int(who[k]) + 1}" + (f", {g[int(who[k])]}" if g else "") + ")")
    ax.axvline(float(np.median(iv_pos)), color="k", ls=":", lw=1.0, label=f"median {np.median(iv_pos):.3g} s")
    ax.set_xscale("log")
    ax.legend(fontsize=7, ncol=3 if res.n > SMALL_FOLLOWERS else min(res.n + 2, 4), loc="best")


# -- entry points -------------------------------------------------------------------------------------
def figure(res, kind: str = "overview"):
    """A matplotlib Figure of ``kind``: "overview" (the paper's layout for small networks, the network-level
    picture otherwise), "network", "traces" (the paper's layout at any size), "coordinates", "velocities",
    "mu", "theta_hat", "events"."""
    if kind == "overview":
        kind = "network" if network_view(res) else "traces"
    if kind == "network":
        return network_figure(res)
    if kind == "traces":
        return traces_figure(res)
    if kind in ("coordinates", "velocities"):
        return coordinates_figure(res, velocities=kind == "velocities")
    if kind == "mu":
        if res.mu is None:
            raise ValueError("mu_i exists for the variable-gain controller only")
        return mu_figure(res)
    if kind == "theta_hat":
        if res.theta_hat is None:
            raise ValueError("theta_hat exists for the adaptive controller only")
        return theta_hat_figure(res)
    if kind == "events":
        return events_figure(res)
    raise ValueError(f"unknown plot kind {kind!r}: expected one of {', '.join(KINDS)}")


def plan(res, which: str = "auto") -> list[tuple[str, str]]:
    """(file name, kind) of the figures ``save_plots`` writes. "auto" and "overview": overview.png (the
    paper's layout of a small network, with coordinates, velocities, μ_i and events; the network-level
    picture of a large one); "all": every figure (coordinates.png, velocities.png, mu.png, theta_hat.png,
    events.png, and network.png when the overview is the paper's layout); "none": nothing."""
    if which not in WHICH:
        raise ValueError(f"unknown plot selection {which!r}: expected one of {', '.join(WHICH)}")
    if which == "none":
        return []
    if which in ("overview", "auto"):
        return [("overview.png", "overview")]
    out = [("coordinates.png", "coordinates"), ("velocities.png", "velocities")]
    if res.mu is not None:
        out.append(("mu.png", "mu"))
    if res.theta_hat is not None:
        out.append(("theta_hat.png", "theta_hat"))
    out += [("events.png", "events"), ("overview.png", "overview")]
    if which == "all" and not network_view(res):
        out.append(("network.png", "network"))
    return out


def save_plots(res, folder: Path, which: str = "auto", parallel: bool | None = None) -> list[Path]:
    """Write the figures of ``plan(res, which)`` into ``folder``. ``parallel`` (default: when there are two
    or more figures, two or more cores, and this process runs one thread): half of the figures are drawn
    by a forked child process while this one draws the rest (Agg rendering is CPU-bound Python; the
    files are the same). A child that fails leaves its figures to this process."""
    folder = Path(folder)
    todo = plan(res, which)
    if parallel is None:
        parallel = len(todo) >= 2 and (os.cpu_count() or 1) >= 2 and _single_threaded()
    mine, theirs = (todo[::2], todo[1::2]) if parallel and hasattr(os, "fork") else (todo, [])
    pid = _fork_drawing(res, folder, theirs) if theirs else None
    if pid is None:
        mine, theirs = todo, []
    for name, kind in mine:
        save_figure(figure(res, kind), folder / name)
    if pid is not None:
        _, status = os.waitpid(pid, 0)
        if not (os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0) \
                or not all((folder / name).is_file() for name, _ in theirs):
            for name, kind in theirs:
                save_figure(figure(res, kind), folder / name)
    return [folder / name for name, _ in todo]


def _single_threaded() -> bool:
    import threading
    return threading.active_count() == 1


def _fork_drawing(res, folder: Path, todo) -> int | None:
    """Fork a child that draws ``todo`` and exits (never returns in the child); its pid, or None."""
    import matplotlib.backends.backend_agg  # noqa: F401  (loaded once, before the fork, for both processes)
    import sys
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        pid = os.fork()
    except OSError:
        return None
    if pid:
        return pid
    code = 1
    try:
        for name, kind in todo:
            save_figure(figure(res, kind), folder / name)
        code = 0
    except BaseException:
        pass
    finally:
        os._exit(code)
