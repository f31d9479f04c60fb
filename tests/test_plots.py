"""Run figures (elgen.sim.plots): the paper's layout for small networks, the network-level overview for
many followers or coordinates, legends naming followers and groups, the statistics drawn, which files
each --plots choice writes, no pyplot. Synthetic SimResults (no simulator) except one CLI run."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from conftest import PAPER, ROOT, run_cli
from elgen.sim import SimResult
from elgen.sim import plots


def fake(n: int, p: int, controller: str = "constant_gain", groups=None, seed: int = 0) -> SimResult:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 10.0, 1001)
    rates = rng.uniform(0.2, 1.0, n)
    q0 = np.linspace(0.1, 0.5, p)
    off = rng.uniform(-1, 1, (n, p))
    q = q0 + off[None] * np.exp(-rates[None, :, None] * t[:, None, None])
    dq = -rates[None, :, None] * (q - q0)
    extra = {"constant_gain": 0, "variable_gain": 1}[controller]
    x = np.concatenate([q, dq, np.cumsum(np.abs(dq).sum(axis=2, keepdims=True), axis=0)[:, :, :extra] * 0.01],
                       axis=2)
    agents, times = [], []
    for i in range(n):
        k = 5 + 3 * i
        ti = np.concatenate([[0.0], np.sort(rng.uniform(0, 10, k))])
        agents += [i] * len(ti)
        times += list(ti)
    order = np.argsort(times, kind="stable")
    ea, et = np.array(agents)[order], np.array(times)[order]
    layout = {"p": p, "controller": controller, "coordinates": [f"q{c + 1}" for c in range(p)]}
    if groups is not None:
        layout["groups"] = groups
    summary = {"spec": "fake", "controller": controller, "trigger": "mixed", "method": "rk4", "status": "ok",
               "events": {"total": int((et > 0).sum())}, "t_final": 10.0, "consensus_tol": 1e-3, "converged": False,
               "final": {"max_position_error": float(np.linalg.norm(q[-1] - q0, axis=1).max()),
                         "max_velocity": float(np.linalg.norm(dq[-1], axis=1).max())}}
    z = np.zeros((len(t), n, 1))
    return SimResult(layout=layout, t=t, x=x, tau=z, memory=z, events_agent=ea, events_time=et,
                     events_step=np.zeros(len(et), int), q0=q0, par=np.zeros((n, 1)), gains=np.zeros((n, 1)),
                     csr=(np.zeros(n + 2, int), np.zeros(0, int), np.zeros(0)), x_final=x[-1], tau_final=z[-1],
                     memory_final=z[-1], summary=summary)


def legend_texts(fig) -> list[str]:
    return [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]


def test_small_network_keeps_the_paper_layout_with_a_legend():
    res = fake(5, 2, "variable_gain")
    assert not plots.network_view(res)
    fig = res.plot()
    assert len(fig.axes) == 2 * 2 + 1 + 1                      # q1 q2, dq1 dq2, mu, events
    assert [ax.get_ylabel() for ax in fig.axes] == ["q1", "q2", "dq1/dt", "dq2/dt", "mu_i", "agent"]
    assert legend_texts(fig) == [f"agent {i}" for i in range(1, 6)] + ["leader"]
    assert [name for name, _ in plots.plan(res)] == ["overview.png"]           # the paper's layout has them all
    assert [name for name, _ in plots.plan(res, "all")] == ["coordinates.png", "velocities.png", "mu.png",
                                                            "events.png", "overview.png", "network.png"]


def test_many_followers_overview_is_the_network_picture_with_the_right_numbers():
    res = fake(40, 2, "variable_gain")
    assert plots.network_view(res)
    fig = res.plot("overview")
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels[:3] == ["||q_i - q_0||", "||dq_i/dt||", "mu_i"] and labels[4] == "intervals"
    assert fig.axes[0].get_yscale() == "log" and fig.axes[1].get_yscale() == "log"
    err = np.linalg.norm(res.q - res.q0, axis=2)
    worst = int(np.argmax(err[-1])) + 1
    iv, who = plots.inter_event_times(res)
    k = int(np.argmin(iv))
    texts = legend_texts(fig)
    assert f"max (at the end: agent {worst})" in texts and "median" in texts and "min–max" in texts
    assert f"shortest {iv[k]:.3g} s (agent {who[k] + 1})" in texts
    ax0 = fig.axes[0]
    med = next(line for line in ax0.get_lines() if line.get_label() == "median")
    np.testing.assert_allclose(med.get_ydata(), np.median(err, axis=1), rtol=1e-12)
    assert [name for name, _ in plots.plan(res)] == ["overview.png"]


def test_event_rate_and_intervals_count_every_event():
    res = fake(9, 1)
    iv, who = plots.inter_event_times(res)
    per = res.events
    assert len(iv) == sum(len(e) - 1 for e in per)                 # t_0 = 0 included, one interval per event
    for i in range(res.n):
        np.testing.assert_allclose(np.sort(iv[who == i]), np.sort(np.diff(per[i])))
    mid, rate, window = plots.event_rate(res, points=200, window=10.0)   # one window = the whole run
    centre = np.argmin(abs(mid - 5.0))
    np.testing.assert_allclose(rate[:, centre] * 10.0, [len(e) - 1 for e in per])


def test_many_coordinates_name_each_follower_and_groups_are_named():
    res = fake(3, 7)
    assert plots.network_view(res)
    texts = legend_texts(res.plot())
    assert {"agent 1", "agent 2", "agent 3"} <= set(texts)
    g = ["arms"] * 4 + ["rovers"] * 6
    res = fake(10, 2, groups=g)
    fig = res.plot("overview")
    texts = legend_texts(fig)
    assert "median, arms" in texts and "median, rovers" in texts and "mean, rovers" in texts
    assert "rovers" in texts                                         # the interval histogram per group
    fig = res.plot("coordinates")
    assert plots.follower_labels(res)[4] == "agent 5 (rovers)"
    assert legend_texts(fig) == [f"agent {i + 1} ({g[i]})" for i in range(10)] + ["leader"]
    res = fake(30, 2, groups=["a"] * 10 + ["b"] * 20)
    assert legend_texts(res.plot("coordinates")) == ["a (10 followers)", "b (20 followers)", "leader"]


def test_large_per_coordinate_traces_use_a_colour_bar_and_a_spread_subset():
    res = fake(250, 2)
    fig = res.plot("coordinates")
    cbar = [ax for ax in fig.axes if ax.get_ylabel() == "follower"]
    assert len(cbar) == 1
    drawn = [line for line in fig.axes[0].get_lines() if line.get_label().startswith("agent ")]
    assert len(drawn) == plots.MAX_TRACES
    assert {drawn[0].get_label(), drawn[-1].get_label()} == {"agent 1", "agent 250"}
    assert "(100 of 250 followers drawn)" in fig._suptitle.get_text()
    assert fig.axes[1].get_xlabel() == "t (s)"


def test_save_choices_and_bad_kind(tmp_path):
    res = fake(8, 2)
    res.save(tmp_path / "auto")
    assert sorted(p.name for p in (tmp_path / "auto").glob("*.png")) == ["overview.png"]
    res.save(tmp_path / "all", plots="all")
    assert sorted(p.name for p in (tmp_path / "all").glob("*.png")) == ["coordinates.png", "events.png",
                                                                      "overview.png", "velocities.png"]
    res.save(tmp_path / "none", plots="none")
    assert not list((tmp_path / "none").glob("*.png"))
    with pytest.raises(ValueError, match="unknown plot kind 'bogus'"):
        res.plot("bogus")
    with pytest.raises(ValueError, match="expected True, False or one of"):
        res.save(tmp_path / "x", plots="sometimes")
    with pytest.raises(ValueError, match="variable-gain controller only"):
        res.plot("mu")
    assert not (tmp_path / "x").exists()


def test_plotting_does_not_import_pyplot():
    code = ("import sys; sys.path.insert(0, 'tests'); from test_plots import fake; import tempfile; "
            "r = fake(8, 2); r.save(tempfile.mkdtemp(), plots='all'); r.plot('traces'); "
            "print('matplotlib.pyplot' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


def test_cli_plots_option(tmp_path, capsys):
    out = tmp_path / "r"
    r = run_cli("simulate", PAPER / "sim2_directed.toml", "--t-end", "0.3", "--out", out, "--plots", "overview")
    assert r.code == 0, r
    assert sorted(p.name for p in out.glob("*.png")) == ["overview.png"]
    from elgen.cli import main
    with pytest.raises(SystemExit) as e:
        main(["simulate", str(PAPER / "sim2_directed.toml"), "--plots", "sometimes"])
    assert e.value.code == 2 and "invalid choice: 'sometimes'" in capsys.readouterr().err
