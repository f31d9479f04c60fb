"""SimResult: the trajectories, event log and summary of one simulation; saving and loading a run folder.

Run folder (written atomically: a temporary folder renamed into place)::

    summary.json      the summary (DESIGN.md §2 schema, plus a few extra keys)
    trajectory.npz    sampled trajectories and everything needed to recompute from them (keys below)
    events.csv        agent,time,step[,group] — every event in time order, t = 0 included (agent 1-based;
                      the follower's group when the spec has [[followers]] groups); with [sensing] also
                      the q and dq the event's hold sampled (measured: columns meas_q1.., meas_dq1..)
    spec.json         the merged spec data (agent inlined, overrides applied): SimResult.spec() rebuilds it
    plant.xml         elgen cosim --plant mujoco: the MuJoCo model (MJCF) that ran
    *.png             overview (the paper's layout for small networks, the network-level picture for large
                      ones: elgen.sim.plots); coordinates, velocities, mu, theta_hat, events as chosen

trajectory.npz keys: t (N,), x (N,n,nx), q (N,n,p), dq (N,n,p), controller_state (N,n,nc), tau (N,n,p)
held input, memory (N,n,nm) event memory (both in force at t, after events at t), mu (N,n) or
theta_hat (N,n,r) when the controller has them, q0 (p,), par (n,npar), gains (n,nk), indptr /
indices / weights (CSR adjacency over n+1 vertices), events_agent (E,) 1-based, events_time (E,),
events_step (E,) in time order, events_delivery (E,) with a [network.link] (NaN: lost), events_sample (E, 2p)
with [sensing] (the measured q, dq each event sampled), event_offsets (n+1,) and event_times (E,) grouped by agent
(agent i's times are event_times[event_offsets[i-1]:event_offsets[i]]), x_final, tau_final,
memory_final, and the layout names (state_names, memory_names, gain_names, ...).
"""
from __future__ import annotations

import csv
import json
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import SpecError

_LAYOUT_KEYS = ("state", "memory", "gains", "errors", "lyapunov", "lyapunov_params", "parameters", "coordinates",
                "theta")


@dataclass
class SimResult:
    layout: dict                 # sizes and names (controller, trigger, p, nx, nm, state, memory, gains, ...)
    t: np.ndarray                # (N,)
    x: np.ndarray                # (N, n, nx) agent states
    tau: np.ndarray              # (N, n, p) held inputs
    memory: np.ndarray           # (N, n, nm) event memory
    events_agent: np.ndarray     # (E,) 0-based follower index, time order, t = 0 events included
    events_time: np.ndarray      # (E,)
    events_step: np.ndarray      # (E,) rk4: step index (t = k h); dopri5: accepted steps so far
    q0: np.ndarray               # (p,)
    par: np.ndarray              # (n, npar)
    gains: np.ndarray            # (n, nk)
    csr: tuple                   # (indptr, indices, weights)
    x_final: np.ndarray
    tau_final: np.ndarray
    memory_final: np.ndarray
    summary: dict
    spec_data: dict | None = field(default=None, repr=False)
    agent_dir: str | None = None
    folder: Path | None = None
    events_delivery: np.ndarray | None = None   # with a [network.link]: when each event's update took effect
                                                # (NaN: lost); None without a link
    events_saturated: np.ndarray | None = None  # with [simulation] saturate: the event's hold was clamped
    events_sample: np.ndarray | None = None     # with [sensing]: (E, 2p) the measured q, dq each event sampled
    extra_files: dict | None = field(default=None, repr=False)   # {file name: text} saved beside the others
                                                                 # (elgen cosim: the MuJoCo model, plant.xml)

    # -- shapes and views ---------------------------------------------------------------------
    @property
    def n(self) -> int:
        return self.x.shape[1]

    @property
    def dof(self) -> int:
        return int(self.layout["p"])

    @property
    def q(self) -> np.ndarray:
        return self.x[:, :, :self.dof]

    @property
    def dq(self) -> np.ndarray:
        return self.x[:, :, self.dof:2 * self.dof]

    @property
    def n_trigger_states(self) -> int:
        """η of a dynamic or custom trigger (the last state entry of each follower)."""
        return int(self.layout.get("trigger_states", 0))

    def agent_nx(self) -> np.ndarray:
        """(n,) each follower's own state length (mixed fleets: its structure's)."""
        if self.mixed:
            sizes = [int(s["nx"]) for s in self.layout["structures"]]
            return np.array([sizes[k] for k in self.layout["structure_of"]])
        return np.full(self.n, int(self.layout["nx"]))

    @property
    def controller_state(self) -> np.ndarray:
        """μ_i or Θ̂_i, (N, n, nc); NaN beyond a follower's own entries (mixed fleets)."""
        nts, p2 = self.n_trigger_states, 2 * self.dof
        if not nts and not self.mixed:
            return self.x[:, :, p2:]
        nx = self.agent_nx()
        out = np.full(self.x.shape[:2] + (int(nx.max()) - p2 - nts,), np.nan)
        for i, w in enumerate(nx):
            out[:, i, :w - p2 - nts] = self.x[:, i, p2:w - nts]
        return out

    @property
    def eta(self) -> np.ndarray | None:
        """η_i(t), (N, n): the state of a dynamic or custom trigger (None without one)."""
        if not self.n_trigger_states:
            return None
        return np.stack([self.x[:, i, w - 1] for i, w in enumerate(self.agent_nx())], axis=1)

    @property
    def mu(self) -> np.ndarray | None:
        """μ_i(t), (N, n): variable-gain controller only."""
        return self.x[:, :, 2 * self.dof] if self.layout["controller"] == "variable_gain" else None

    @property
    def theta_hat(self) -> np.ndarray | None:
        """Θ̂_i(t), (N, n, r): adaptive controller only."""
        return self.controller_state if self.layout["controller"] == "adaptive" else None

    @property
    def status(self) -> str:
        return self.summary["status"]

    @property
    def converged(self) -> bool:
        return bool(self.summary["converged"])

    @property
    def events(self) -> list[np.ndarray]:
        """Per-agent event times, t = 0 (t_0^i) included; ``events[i-1]`` is follower i's."""
        from .metrics import split_events
        return split_events(self.events_agent, self.events_time, self.n)

    def saturated_intervals(self) -> list[tuple[int, float, float]]:
        """([simulation] saturate) every (agent 0-based, start, end) during which an agent's held input was
        clamped: from an event whose hold was clamped to that agent's next event (or the end of the run)."""
        sat = self.events_saturated
        if sat is None or not np.any(sat):
            return []
        out = []
        t_end = float(self.t[-1]) if len(self.t) else 0.0
        for i in range(self.n):
            idx = np.nonzero(self.events_agent == i)[0]
            idx = idx[np.argsort(self.events_time[idx], kind="stable")]
            for k, e in enumerate(idx):
                if sat[e]:
                    end = float(self.events_time[idx[k + 1]]) if k + 1 < len(idx) else t_end
                    out.append((i, float(self.events_time[e]), end))
        return out

    def event_steps(self) -> list[np.ndarray]:
        order = np.lexsort((self.events_time, self.events_agent))
        a, s = self.events_agent[order], self.events_step[order]
        b = np.searchsorted(a, np.arange(self.n + 1))
        return [s[b[i]:b[i + 1]] for i in range(self.n)]

    # -- recomputation on the samples -----------------------------------------------------------
    def neighbour_sums(self) -> tuple[np.ndarray, np.ndarray]:
        """s_q,i(t) and s_v,i(t) at the samples, each (N, n, p)."""
        import scipy.sparse as sp
        indptr, indices, weights = self.csr
        A = sp.csr_matrix((weights, indices, indptr), shape=(self.n + 1, self.n + 1))[1:]
        deg = np.asarray(A.sum(axis=1)).ravel()
        N, p, n = len(self.t), self.dof, self.n
        Qa = np.concatenate([np.broadcast_to(self.q0, (N, 1, p)), self.q], axis=1)      # leader first
        Va = np.concatenate([np.zeros((N, 1, p)), self.dq], axis=1)
        mul = lambda B: (A @ B.transpose(1, 0, 2).reshape(n + 1, N * p)).reshape(n, N, p).transpose(1, 0, 2)
        sq = deg[None, :, None] * self.q - mul(Qa)       # Σ_j a_ij (q_i − q_j)
        sv = deg[None, :, None] * self.dq - mul(Va)      # Σ_j a_ij (q̇_i − q̇_j), q̇_0 = 0
        return sq, sv

    def law(self):
        """The symbolic AgentLaw of this run (rebuilt from the saved spec; one structure)."""
        from ..control import law_for_spec
        return law_for_spec(self.spec())

    @property
    def mixed(self) -> bool:
        """Followers of different model structure (their rows padded with NaN to the widest)."""
        return bool(self.layout.get("mixed"))

    def structure_members(self) -> list[tuple[object, np.ndarray]]:
        """(AgentLaw, 0-based follower indices) per structure: one entry for a homogeneous run."""
        if not self.mixed:
            return [(self.law(), np.arange(self.n))]
        from ..control.inputs import laws_for_spec
        laws = laws_for_spec(self.spec())
        of = np.asarray(self.layout["structure_of"])
        return [(law, np.nonzero(of == k)[0]) for k, law in enumerate(laws)]

    def _eval(self, fname: str, extra: np.ndarray | None = None) -> np.ndarray:
        sq_all, sv_all = self.neighbour_sums()
        parts = []
        for law, idx in self.structure_members():
            f = getattr(law, fname)
            N, n = len(self.t), len(idx)
            sq, sv = sq_all[:, idx], sv_all[:, idx]
            x = self.x[:, idx, :law.nx]
            F = f.map(N * n)
            flat = lambda a: np.ascontiguousarray(a).reshape(N * n, -1).T
            par = np.broadcast_to(self.par[idx, :law.npar], (N, n, law.npar))
            k = np.broadcast_to(self.gains[idx, :law.nk], (N, n, law.nk))
            if fname == "errors":
                out = F(flat(x), flat(sq), flat(sv), flat(self.memory[:, idx]), flat(par), flat(k))
            else:
                q0 = np.broadcast_to(self.q0, (N, n, self.dof))
                w = (np.zeros((n, law.nw)) if extra is None else
                     np.asarray(extra, float).reshape(self.n, law.nw)[idx])
                out = F(flat(x), flat(sq), flat(sv), flat(q0), flat(par), flat(k), flat(np.broadcast_to(w, (N, n, law.nw))))
            parts.append((idx, np.array(out).T.reshape(N, n, -1)))
        width = parts[0][1].shape[2]
        res = np.empty((len(self.t), self.n, width))
        for idx, vals in parts:
            res[:, idx] = vals
        return res

    def errors(self) -> np.ndarray:
        """The trigger's measurement errors at the samples, (N, n, len(layout['errors'])): e_i (and ε_i)."""
        return self._eval("errors")

    def lyapunov_terms(self, w=None) -> np.ndarray:
        """Per-agent Lyapunov pieces at the samples, (N, n, len(layout['lyapunov'])); the network V is their
        sum over agents and pieces. ``w`` (n, nw): variable_gain μ̄ (scalar or per agent), constant_gain γ_i
        (the diagonal of Γ); adaptive needs none."""
        law = self.structure_members()[0][0]
        if law.nw and w is None:
            raise ValueError(f"lyapunov_terms needs w = {list(law.lyap_param_names)} for {law.controller}")
        if law.nw:
            w = np.broadcast_to(np.asarray(w, float).reshape(-1, law.nw), (self.n, law.nw))
        return self._eval("lyapunov", w)

    # -- spec ------------------------------------------------------------------------------------
    def spec(self):
        """The spec of this run (from the saved merged data)."""
        if self.spec_data is None:
            raise SpecError("this result has no saved spec data")
        from ..spec import spec_from_dict
        return spec_from_dict(self.spec_data, name=self.summary.get("spec", "spec"),
                              base_dir=self.agent_dir or ".")

    # -- saving ----------------------------------------------------------------------------------
    def arrays(self) -> dict:
        from .metrics import split_events
        per = split_events(self.events_agent, self.events_time, self.n)
        offsets = np.concatenate([[0], np.cumsum([len(e) for e in per])]).astype(np.int64)
        out = {"t": self.t, "x": self.x, "q": self.q, "dq": self.dq, "controller_state": self.controller_state,
               "tau": self.tau, "memory": self.memory, "q0": self.q0, "par": self.par, "gains": self.gains,
               "indptr": self.csr[0], "indices": self.csr[1], "weights": self.csr[2],
               "events_agent": self.events_agent + 1, "events_time": self.events_time,
               "events_step": self.events_step, "event_offsets": offsets,
               "event_times": np.concatenate(per) if per else np.zeros(0),
               "x_final": self.x_final, "tau_final": self.tau_final, "memory_final": self.memory_final}
        if self.events_delivery is not None:
            out["events_delivery"] = self.events_delivery
        if self.events_saturated is not None:
            out["events_saturated"] = self.events_saturated
        if self.events_sample is not None:
            out["events_sample"] = self.events_sample
        if self.mu is not None:
            out["mu"] = self.mu
        if self.theta_hat is not None:
            out["theta_hat"] = self.theta_hat
        if self.eta is not None:
            out["eta"] = self.eta
        for k in _LAYOUT_KEYS:
            if k in self.layout:
                out[f"{k}_names"] = np.array(self.layout[k], dtype=str)
        return out

    def save(self, folder: str | os.PathLike, plots: bool | str = True, plot_worker=None) -> Path:
        """Write the run folder atomically (a temporary folder renamed into place). Returns the folder.
        ``plots``: True or "auto" (the figures that suit the network's size), "overview", "all", False or
        "none" (see elgen.sim.plots.plan). ``plot_worker`` (elgen.cli.plot_worker.PlotWorker): the figures
        are drawn by it into the renamed folder (each PNG atomically), or here if it fails."""
        which = ("auto" if plots else "none") if isinstance(plots, bool) else plots
        from .plots import WHICH
        if which not in WHICH:
            raise ValueError(f"plots={plots!r}: expected True, False or one of {', '.join(WHICH)}")
        from ..files import jsonable, replace_dir
        folder = Path(folder).resolve()
        folder.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.tmp-", dir=folder.parent))
        try:
            (tmp / "summary.json").write_text(json.dumps(jsonable(self.summary), indent=2) + "\n")
            np.savez_compressed(tmp / "trajectory.npz", **self.arrays())
            groups = self.layout.get("groups")
            dl = self.events_delivery
            sat = self.events_saturated
            smp = self.events_sample
            coords = list(self.layout.get("coordinates") or [f"q{c + 1}" for c in range(self.dof)])
            with open(tmp / "events.csv", "w", newline="") as fh:
                out = csv.writer(fh, lineterminator="\n")
                out.writerow(["agent", "time", "step"] + (["group"] if groups else [])
                             + (["delivered_at", "lost"] if dl is not None else [])
                             + (["saturated"] if sat is not None else [])
                             + ([f"meas_{c}" for c in coords] + [f"meas_d{c}" for c in coords] if smp is not None else []))
                for k, (a, t, s) in enumerate(zip(self.events_agent, self.events_time, self.events_step)):
                    row = [int(a) + 1, repr(float(t)), int(s)] + ([groups[int(a)]] if groups else [])
                    if dl is not None:
                        lost = bool(np.isnan(dl[k]))
                        row += ["" if lost else repr(float(dl[k])), int(lost)]
                    if sat is not None:
                        row.append(int(bool(sat[k])))
                    if smp is not None:
                        row += [repr(float(v)) for v in smp[k]]
                    out.writerow(row)
            meta = {"layout": self.layout, "spec_data": self.spec_data, "agent_dir": self.agent_dir}
            (tmp / "spec.json").write_text(json.dumps(jsonable(meta), indent=1) + "\n")
            for name, text in (self.extra_files or {}).items():
                (tmp / Path(name).name).write_text(text)
            if which != "none" and plot_worker is None:
                from .plots import save_plots
                save_plots(self, tmp, which)
            replace_dir(tmp, folder)
            tmp = None
        finally:
            if tmp is not None:
                shutil.rmtree(tmp, ignore_errors=True)
                if plot_worker is not None:
                    plot_worker.cancel()
        self.folder = folder
        if plot_worker is not None:
            if which == "none":
                plot_worker.cancel()
            elif not plot_worker.draw(folder, which):
                from .plots import save_plots
                save_plots(self, folder, which)
        return folder

    def plot(self, kind: str = "overview", path: str | os.PathLike | None = None):
        """A matplotlib Figure of this run (no pyplot involved): "overview" (the paper's layout for small
        networks, the network-level picture of errors, speeds, event rate and inter-event times for large
        ones), "network", "traces", "coordinates", "velocities", "mu", "theta_hat", "events". With ``path``
        the figure is also saved there as PNG."""
        from .plots import figure, save_figure
        fig = figure(self, kind)
        if path is not None:
            save_figure(fig, Path(path))
        return fig

    @classmethod
    def load(cls, folder: str | os.PathLike) -> "SimResult":
        folder = Path(folder)
        for name in ("summary.json", "trajectory.npz", "spec.json"):
            if not (folder / name).is_file():
                raise SpecError(f"'{folder}' is not an elgen run folder: {name} is missing")
        summary = json.loads((folder / "summary.json").read_text())
        meta = json.loads((folder / "spec.json").read_text())
        with np.load(folder / "trajectory.npz") as z:
            d = {k: z[k] for k in z.files}
        return cls(layout=meta["layout"], t=d["t"], x=d["x"], tau=d["tau"], memory=d["memory"],
                   events_agent=d["events_agent"].astype(np.int64) - 1, events_time=d["events_time"],
                   events_step=d["events_step"].astype(np.int64), q0=d["q0"], par=d["par"], gains=d["gains"],
                   csr=(d["indptr"], d["indices"], d["weights"]), x_final=d["x_final"], tau_final=d["tau_final"],
                   memory_final=d["memory_final"], summary=summary, spec_data=meta.get("spec_data"),
                   agent_dir=meta.get("agent_dir"), folder=folder.resolve(), events_delivery=d.get("events_delivery"),
                   events_saturated=d.get("events_saturated"), events_sample=d.get("events_sample"))

    def __repr__(self) -> str:
        s = self.summary
        return (f"<SimResult {s.get('spec')}: {s.get('controller')}/{s.get('trigger')} {s.get('method')}, "
                f"{self.n} agents, t_final {s.get('t_final')}, {s['events']['total']} events, status {s['status']}>")
