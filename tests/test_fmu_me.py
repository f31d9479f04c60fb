"""The network as an FMI 2.0 Model Exchange FMU (elgen fmu --interface me): validated by FMPy, integrated by
FMPy's CVode with the triggers as event indicators and compared with elgen's own dopri5 run (an independent
integrator and event locator), its time events for the periodic rule, its FMU state, its refusals."""
from __future__ import annotations

import ctypes

import numpy as np
import pytest

import elgen
from conftest import PAPER

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Model  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402
from fmu_support import callbacks  # noqa: E402

DYN = ["trigger.kind=dynamic", "trigger.lambda=2.0", "trigger.theta=1.0", "trigger.eta0=0.1"]
TIGHT = ["simulation.rtol=1e-12", "simulation.atol=1e-14", "simulation.output_step=0.01"]


def _spec(name, overrides=()):
    return elgen.load_spec(PAPER / f"{name}.toml", list(overrides))


@pytest.fixture(scope="module")
def me_fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("me_fmus")
    cases = {"sim2_directed": (), "sim1_undirected": (), "sim3_adaptive": (), "periodic": ["trigger.period=0.005"],
             "dynamic": DYN}
    made = {}
    for key, ov in cases.items():
        name = key if key.startswith("sim") else "sim2_directed"
        made[key] = elgen.export_fmu(_spec(name, ov), "network", interface="me", out=out / f"{key}_me.fmu")
    return made


def me_events(r, n):
    """(follower, time) of every event of an FMPy ME result (record_events: a row before and after each event;
    events[i] counts up across an event), in time order."""
    ev = []
    for i in range(n):
        c = r[f"events[{i + 1}]"]
        ev += [(i, float(r["time"][j])) for j in np.nonzero(np.diff(c) > 0)[0] + 1]
    return sorted(ev, key=lambda e: (e[1], e[0]))


def compare_with_dopri5(f, spec, t_end, rtol=1e-12):
    """(event-time differences per follower, trajectory difference, ME events, dopri5 events)."""
    r = simulate_fmu(str(f.path), fmi_type="ModelExchange", solver="CVode", stop_time=t_end, output_interval=0.01,
                     relative_tolerance=rtol)
    ref = elgen.simulate(spec, method="dopri5", t_end=t_end)
    n, p = spec.n, spec.dof
    ev_me = me_events(r, n)
    ev_d = sorted([(int(a), float(t)) for a, t in zip(ref.events_agent, ref.events_time) if t > 0],
                  key=lambda e: (e[1], e[0]))
    dts = []
    for i in range(n):
        a = [t for ag, t in ev_me if ag == i]
        b = [t for ag, t in ev_d if ag == i]
        m = min(len(a), len(b))
        dts.append(np.abs(np.array(a[:m]) - np.array(b[:m])))
    rows = [np.nonzero(np.isclose(r["time"], t, rtol=0, atol=1e-12))[0][-1] for t in ref.t]   # after any event
    q = np.stack([np.stack([r[f"q[{i + 1},{k + 1}]"][rows] for k in range(p)], -1) for i in range(n)], 1)
    dq = np.stack([np.stack([r[f"dq[{i + 1},{k + 1}]"][rows] for k in range(p)], -1) for i in range(n)], 1)
    traj = max(np.abs(q - ref.q).max(), np.abs(dq - ref.dq).max())
    return dts, traj, ev_me, ev_d


@pytest.mark.parametrize("key", ["sim2_directed", "sim1_undirected", "sim3_adaptive", "dynamic"])
def test_fmpy_validates_the_model_exchange_fmu(me_fmus, key):
    f = me_fmus[key]
    assert validate_fmu(str(f.path)) == []
    md = read_model_description(str(f.path))
    spec = _spec(key if key.startswith("sim") else "sim2_directed", DYN if key == "dynamic" else ())
    nc = {"sim2_directed": 0, "sim1_undirected": 1, "sim3_adaptive": spec.follower_model(0)[0].n_theta,
          "dynamic": 1}[key]
    assert md.modelExchange is not None and md.coSimulation is None
    assert md.modelExchange.canGetAndSetFMUstate and md.modelExchange.canSerializeFMUstate
    assert md.numberOfEventIndicators == spec.n
    assert md.numberOfContinuousStates == spec.n * (2 * spec.dof + nc)
    states = [d.variable.derivative.name for d in md.derivatives]
    assert states[:4] == ["q[1,1]", "q[1,2]", "dq[1,1]", "dq[1,2]"]      # the driver's order, follower by follower
    if key == "sim1_undirected":
        assert states[4] == "mu[1]"
    if key == "dynamic":
        assert states[4] == "eta[1]"


def test_sim2_under_cvode_matches_dopri5(me_fmus):
    """Simulation 2 over 3 s: the same events per follower as elgen's dopri5 (rtol 1e-12), each within 1e-6 s,
    and the trajectories within 1e-6 at every output point."""
    spec = _spec("sim2_directed", TIGHT)
    dts, traj, ev_me, ev_d = compare_with_dopri5(me_fmus["sim2_directed"], spec, 3.0)
    assert len(ev_d) > 100
    assert [sum(1 for a, _ in ev_me if a == i) for i in range(spec.n)] == \
           [sum(1 for a, _ in ev_d if a == i) for i in range(spec.n)]
    assert max(d.max() for d in dts) < 1e-6
    assert traj < 1e-6


@pytest.mark.parametrize("key,t_end", [("sim1_undirected", 1.0), ("sim3_adaptive", 0.5), ("dynamic", 1.0)])
def test_controller_and_trigger_states_as_continuous_states_match_dopri5(me_fmus, key, t_end):
    """μ_i (variable gain), Θ̂_i (adaptive) and a dynamic trigger's η_i integrated by CVode with q, q̇: the events
    and trajectories of elgen's dopri5. Simulation 3 triggers densely (about 2000 events in its first 0.5 s) and
    is too sensitive for 1e-6 beyond that: dopri5 against itself (rtol 1e-12 vs 1e-13) already parts by 1e-5 s
    in its event times at 1 s."""
    name = key if key.startswith("sim") else "sim2_directed"
    spec = _spec(name, TIGHT + (DYN if key == "dynamic" else []))
    dts, traj, ev_me, ev_d = compare_with_dopri5(me_fmus[key], spec, t_end)
    assert len(ev_me) == len(ev_d) > spec.n
    assert [a for a, _ in ev_me] == [a for a, _ in ev_d]
    assert max(d.max() for d in dts) < 1e-6 and traj < 1e-6


def test_periodic_rule_gives_time_events_at_the_sample_instants(me_fmus):
    """The periodic rule: no event indicators, a time event at every multiple of the period; the events are
    dopri5's (which ends its steps at the same instants) at the same instants."""
    f = me_fmus["periodic"]
    md = read_model_description(str(f.path))
    assert md.numberOfEventIndicators == 0
    spec = _spec("sim2_directed", ["trigger.period=0.005"] + TIGHT)
    dts, traj, ev_me, ev_d = compare_with_dopri5(f, spec, 1.0)
    assert len(ev_me) == len(ev_d) > spec.n and [a for a, _ in ev_me] == [a for a, _ in ev_d]
    times = np.array([t for _, t in ev_me])
    assert np.abs(times / 0.005 - np.round(times / 0.005)).max() < 1e-9
    assert max(d.max() for d in dts) < 1e-9 and traj < 1e-6


@pytest.mark.slow
def test_periodic_rule_with_a_period_that_is_not_a_multiple_of_h(tmp_path):
    """Model Exchange has no rk4 grid: a dopri5 spec's period (7.3 ms, not a multiple of h) gives its events."""
    spec = _spec("sim2_directed", ["simulation.method=dopri5", "trigger.period=7.3e-3"] + TIGHT)
    f = elgen.export_fmu(spec, "network", interface="me", out=tmp_path / "p.fmu")
    dts, traj, ev_me, ev_d = compare_with_dopri5(f, spec, 1.0)
    assert len(ev_me) == len(ev_d) > spec.n and max(d.max() for d in dts) < 1e-9


class Master:
    """A minimal deterministic ME master: classical RK4 at a fixed step, an event at a step's end where an
    indicator has reached 0 (enough to drive the FMU's calls; the accuracy tests use CVode)."""

    def __init__(self, f, name="a"):
        md = read_model_description(str(f.path))
        self.md = md
        self.m = FMU2Model(guid=md.guid, unzipDirectory=extract(str(f.path)),
                           modelIdentifier=md.modelExchange.modelIdentifier, instanceName=name)
        self.m.instantiate(callbacks=callbacks())
        self.m.setupExperiment(startTime=0.0)
        self.m.enterInitializationMode()
        self.m.exitInitializationMode()
        self.m.newDiscreteStates()
        self.m.enterContinuousTimeMode()
        self.nx, self.nz = md.numberOfContinuousStates, md.numberOfEventIndicators
        self.x = np.zeros(self.nx)
        self.dx = np.zeros(self.nx)
        self.z = np.zeros(self.nz)
        self.t = 0.0
        self.m.getContinuousStates(self.x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), self.nx)

    def _f(self, t, x):
        self.m.setTime(t)
        self.m.setContinuousStates(x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), self.nx)
        self.m.getDerivatives(self.dx.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), self.nx)
        return self.dx.copy()

    def run(self, steps, h=1e-3):
        out = []
        for _ in range(steps):
            t, x = self.t, self.x
            k1 = self._f(t, x)
            k2 = self._f(t + h / 2, x + h / 2 * k1)
            k3 = self._f(t + h / 2, x + h / 2 * k2)
            k4 = self._f(t + h, x + h * k3)
            self.x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            self.t = t + h
            self.m.setTime(self.t)
            self.m.setContinuousStates(self.x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), self.nx)
            self.m.completedIntegratorStep()
            self.m.getEventIndicators(self.z.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), self.nz)
            if (self.z >= 0).any():
                self.m.enterEventMode()
                self.m.newDiscreteStates()
                self.m.enterContinuousTimeMode()
            out.append(tuple(self.x) + tuple(self.m.getInteger(list(range(self.nz)))))
        return out


def test_model_exchange_state_save_restore_reruns_bit_identically(me_fmus):
    f = me_fmus["sim1_undirected"]
    a = Master(f)
    a.run(300)
    st = a.m.getFMUstate()
    t1, x1 = a.t, a.x.copy()
    first = a.run(300)
    assert first[-1][-1] > 1                                       # follower 5 had events after t1
    a.m.setFMUstate(st)
    a.t, a.x = t1, x1.copy()
    again = a.run(300)
    assert first == again
    b = Master(f, "b")                                             # the bytes, into another instance
    b.m.setFMUstate(b.m.deSerializeFMUstate(a.m.serializeFMUstate(st)))
    b.t, b.x = t1, x1.copy()
    assert b.run(300) == first
    for m in (a, b):
        m.m.terminate()
        m.m.freeInstance()


def test_model_exchange_calls_out_of_place_are_errors(me_fmus, capsys):
    f = me_fmus["sim2_directed"]
    a = Master(f)
    buf = np.zeros(a.nx)
    ptr = buf.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
    for call in (lambda: a.m.newDiscreteStates(),                  # continuous-time mode
                 lambda: a.m.getDerivatives(ptr, a.nx - 1),        # a wrong size
                 lambda: a.m.setContinuousStates(np.full(a.nx, np.nan).ctypes.data_as(
                     ctypes.POINTER(ctypes.c_double)), a.nx),      # not finite
                 lambda: a.m.setTime(-1.0)):
        with pytest.raises(FMICallException):
            call()
    out = capsys.readouterr().out
    for words in ("fmi2NewDiscreteStates is not allowed in continuous-time mode", "nx = 19, this FMU has 20",
                  "is not finite (the states are not set)", "not before the start time"):
        assert words in out, (words, out)
    dll = a.m.dll
    assert dll.fmi2DoStep(ctypes.c_void_p(a.m.component), ctypes.c_double(0.0), ctypes.c_double(0.01), 0) == 3
    a.run(10)                                                      # still usable
    a.m.freeInstance()


def test_cli_model_exchange_refusals(cli, tmp_path):
    spec = PAPER / "sim2_directed.toml"
    r = cli("fmu", spec, "--interface", "me", "--out", tmp_path / "a.fmu")
    assert r.code == 2 and "--interface" in r.err and "--kind network" in r.err and "Traceback" not in r.err
    r = cli("fmu", spec, "--kind", "network", "--interface", "me", "--fmi-version", "3", "--out", tmp_path / "b.fmu")
    assert r.code == 2 and "--fmi-version" in r.err
    r = cli("fmu", spec, "--kind", "network", "--interface", "me", "--set", "network.link.loss=0.1",
            "--out", tmp_path / "c.fmu")
    assert r.code == 2 and "link" in r.err and "--interface cs" in r.err
    assert not list(tmp_path.glob("*.fmu"))


@pytest.mark.slow
def test_mixed_fleet_model_exchange_matches_dopri5(tmp_path):
    """Followers of different models and structures in one ME FMU (each follower's row of the state in the
    driver's order): validated, and under CVode the events and trajectories of dopri5 over 1 s."""
    from conftest import ROOT
    spec = elgen.load_spec(ROOT / "specs" / "examples" / "mixed_fleet_2dof.toml", TIGHT)
    f = elgen.export_fmu(spec, "network", interface="me", out=tmp_path / "mixed_me.fmu")
    assert validate_fmu(str(f.path)) == []
    dts, traj, ev_me, ev_d = compare_with_dopri5(f, spec, 1.0)
    assert len(ev_me) == len(ev_d) > spec.n and [a for a, _ in ev_me] == [a for a, _ in ev_d]
    assert max(d.max() for d in dts if len(d)) < 1e-6 and traj < 1e-6
