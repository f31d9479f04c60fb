"""FMI 3.0 Co-Simulation FMUs (elgen fmu --fmi-version 3): validated by FMPy, array variables, the same results
as the FMI 2.0 FMUs at every communication point (bit for bit), FMU state, refusals."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import elgen
from conftest import PAPER
from elgen.control import runtime_inputs

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.fmi3 import FMU3Slave, fmi3Float64, fmi3ValueReference  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402
from fmu_support import callbacks  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from twolink_plant import neighbour_sums, plant_rhs  # noqa: E402


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("fmus3")
    made = {}
    for name in ("sim2_directed", "sim3_adaptive"):
        spec = elgen.load_spec(PAPER / f"{name}.toml")
        for kind in ("controller", "network"):
            for v in (2, 3):
                made[name, kind, v] = elgen.export_fmu(spec, kind, fmi_version=v, out=out / f"{name}_{kind}_{v}.fmu")
    return made


@pytest.mark.parametrize("name", ["sim2_directed", "sim3_adaptive"])
@pytest.mark.parametrize("kind", ["controller", "network"])
def test_fmpy_validates_the_fmi3_fmu_and_its_arrays(fmus, name, kind):
    f = fmus[name, kind, 3]
    assert validate_fmu(str(f.path)) == []
    md = read_model_description(str(f.path))
    assert md.fmiVersion == "3.0" and md.coSimulation.modelIdentifier == f.model_identifier
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    shape = {v.name: tuple(v.shape or ()) for v in md.modelVariables}
    assert shape["time"] == () and md.modelVariables[0].causality == "independent"
    if kind == "network":
        assert shape["q"] == (5, 2) and shape["tau"] == (5, 2) and shape["events"] == (5,)
        assert shape["q_init"] == (5, 2) and shape["leader"] == (2,) and shape["m2"] == (5,)
        assert shape["max_internal_steps"] == ()
    else:
        assert shape["q"] == (2,) and shape["tau"] == (2,) and shape["event"] == ()
    if name == "sim3_adaptive":
        assert shape["K"] == ((5, 2) if kind == "network" else (2,))
        assert shape["theta_hat0"] == ((5, 5) if kind == "network" else (5,))
    # the array's start values are the FMI 2.0 scalars' start values, row-major
    md2 = read_model_description(str(fmus[name, kind, 2].path))
    s2 = {v.name: v.start for v in md2.modelVariables}
    if kind == "network":
        q0 = next(v for v in md.modelVariables if v.name == "q_init").start
        assert [float(x) for x in str(q0).split()] == [float(s2[f"q_init[{i},{k}]"]) for i in range(1, 6)
                                                       for k in (1, 2)]
    tau = next(u for u in md.outputs if u.variable.name == "tau")
    assert {d.name for d in tau.dependencies} == ({"q", "dq", "sq", "sv"} if kind == "controller" else set())


@pytest.mark.parametrize("name,t_end", [("sim2_directed", 3.0), ("sim3_adaptive", 1.0)])
def test_fmi3_network_equals_fmi2_network_at_every_output_point(fmus, name, t_end):
    a = simulate_fmu(str(fmus[name, "network", 2].path), stop_time=t_end, output_interval=0.01)
    b = simulate_fmu(str(fmus[name, "network", 3].path), stop_time=t_end, output_interval=0.01)
    assert np.array_equal(a["time"], b["time"]) and len(a) == int(round(t_end / 0.01)) + 1
    for nm in ("q", "dq", "tau"):
        two = np.stack([np.stack([a[f"{nm}[{i},{k}]"] for k in (1, 2)], -1) for i in range(1, 6)], 1)
        assert np.array_equal(two, b[nm]), nm
    assert np.array_equal(np.stack([a[f"events[{i}]"] for i in range(1, 6)], -1), b["events"])
    assert b["events"][-1].sum() > 5


def _pair(fmus, name, kind, n):
    """n FMI 2.0 and n FMI 3.0 instances of the same FMU, initialized."""
    out = []
    for v, cls in ((2, FMU2Slave), (3, FMU3Slave)):
        f = fmus[name, kind, v]
        md = read_model_description(str(f.path))
        unz = extract(str(f.path))
        xs = []
        for i in range(n):
            s = cls(guid=md.guid, unzipDirectory=unz, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=f"f{i + 1}")
            if v == 2:
                s.instantiate(callbacks=callbacks())
                s.setupExperiment(startTime=0.0)
                s.enterInitializationMode()
            else:
                s.instantiate()
                s.enterInitializationMode(startTime=0.0)
            s.exitInitializationMode()
            xs.append(s)
        out.append(({v.name: v.valueReference for v in md.modelVariables}, xs))
    return out


def test_fmi3_controller_equals_fmi2_controller_in_a_master_loop(fmus):
    """Five FMI 2.0 and five FMI 3.0 instances of the Sim-3 controller FMU driven side by side by one master
    loop (a NumPy plant by RK4, τ from the FMI 2.0 instances): the same τ, event flag and count at every step."""
    spec = elgen.load_spec(PAPER / "sim3_adaptive.toml")
    T, h, p = 0.05, spec.simulation.step, 2
    (vr2, f2), (vr3, f3) = _pair(fmus, "sim3_adaptive", "controller", spec.n)
    ri = runtime_inputs(spec, elgen.codegen(spec).law)
    ins2 = [vr2[f"{b}[{k + 1}]"] for b in ("q", "dq", "sq", "sv") for k in range(p)]
    ins3 = [vr3[b] for b in ("q", "dq", "sq", "sv")]
    X, tau = ri.x0[:, :2 * p].copy(), np.zeros((spec.n, p))      # the plant's state (Θ̂_i: inside the FMUs)
    csr = spec.network.csr()
    events = 0
    for k in range(int(round(T / h)) + 1):
        if k > 0:
            k1 = plant_rhs(X, tau, ri.par)
            k2 = plant_rhs(X + 0.5 * h * k1, tau, ri.par)
            k3 = plant_rhs(X + 0.5 * h * k2, tau, ri.par)
            k4 = plant_rhs(X + h * k3, tau, ri.par)
            X = X + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        sq, sv = neighbour_sums(X[:, :p], X[:, p:], ri.q0, csr)
        for i in range(spec.n):
            u = [*X[i, :p], *X[i, p:], *sq[i], *sv[i]]
            f2[i].setReal(ins2, u)
            f3[i].setFloat64(ins3, u)
            tau[i] = f2[i].getReal([vr2["tau[1]"], vr2["tau[2]"]])
            assert f3[i].getFloat64([vr3["tau"]], nValues=p) == list(tau[i])
            e2 = f2[i].getBoolean([vr2["event"]])[0]
            assert f3[i].getBoolean([vr3["event"]]) == [e2]
            events += e2
            f2[i].doStep(k * h, h)
            f3[i].doStep(k * h, h)
    assert events > spec.n
    assert [s.getInt32([vr3["events"]])[0] for s in f3] == [s.getInteger([vr2["events"]])[0] for s in f2]
    for s in f2 + f3:
        s.terminate()
        s.freeInstance()


def test_fmi3_state_rollback_and_serialisation(fmus):
    (_, _), (vr, (s, t)) = _pair(fmus, "sim2_directed", "network", 2)

    def run(x, k0, k1):
        rows = []
        for k in range(k0, k1):
            x.doStep(k * 0.01, 0.01)
            rows.append((tuple(x.getFloat64([vr["q"], vr["tau"]], nValues=20)), tuple(x.getInt32([vr["events"]], nValues=5))))
        return rows

    run(s, 0, 100)
    st = s.getFMUState()
    first = run(s, 100, 200)
    s.setFMUState(st)
    assert run(s, 100, 200) == first
    t.setFMUState(t.deserializeFMUState(s.serializeFMUState(st)))
    assert run(t, 100, 200) == first
    s.freeFMUState(st)
    for x in (s, t):
        x.freeInstance()


def test_fmi3_refusals(fmus):
    f = fmus["sim2_directed", "network", 3]
    md = read_model_description(str(f.path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    msgs = []
    s = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(f.path)), modelIdentifier=md.coSimulation.modelIdentifier)
    s.instantiate(logMessage=lambda env, status, cat, msg: msgs.append(msg.decode()))
    s.enterInitializationMode(startTime=0.0)
    start = s.getFloat64([vr["beta1"]], nValues=5)
    with pytest.raises(FMICallException):                         # one element outside its valid set
        s.setFloat64([vr["beta1"]], [0.6, 0.6, -1.0, 0.6, 0.6])
    assert s.getFloat64([vr["beta1"]], nValues=5) == start         # nothing was set
    refs, values = (fmi3ValueReference * 1)(vr["q"]), (fmi3Float64 * 3)()
    with pytest.raises(FMICallException):                         # nValues does not match the array
        s.fmi3GetFloat64(s.component, refs, 1, values, 3)
    with pytest.raises(FMICallException):
        s.setFloat64([vr["time"]], [1.0])
    with pytest.raises(FMICallException):
        s.setInt32([vr["max_internal_steps"]], [0])
    s.exitInitializationMode()
    with pytest.raises(FMICallException):
        s.doStep(0.0, 1e9)
    s.doStep(0.0, 0.01)
    joined = "\n".join(msgs)
    for words in ("beta1[3] = -1 is outside its valid set", "hold 10 values, nValues = 3",
                  "time is the independent variable", "max_internal_steps = 0", "more than max_internal_steps"):
        assert words in joined, (words, joined)
    s.freeInstance()
    with pytest.raises(Exception):                                 # event mode asked for: refused
        FMU3Slave(guid=md.guid, unzipDirectory=extract(str(f.path)),
                  modelIdentifier=md.coSimulation.modelIdentifier).instantiate(eventModeUsed=True)


def test_cli_writes_an_fmi3_fmu(cli, tmp_path):
    r = cli("fmu", PAPER / "sim2_directed.toml", "--kind", "network", "--fmi-version", "3", "--out",
            tmp_path / "n3.fmu", "--json")
    assert r.code == 0, r
    assert '"fmi_version": 3' in r.out and validate_fmu(str(tmp_path / "n3.fmu")) == []
    r = cli("fmu", PAPER / "sim2_directed.toml", "--fmi-version", "4", "--out", tmp_path / "x.fmu")
    assert r.code == 2 and "--fmi-version" in r.err and "Traceback" not in r.err


@pytest.mark.slow
def test_mixed_fleet_fmi3_arrays_and_results(tmp_path):
    """A mixed fleet: a parameter every follower has is an array over the followers, one only some have a
    variable per follower (l1_f4); the FMI 3.0 network equals the FMI 2.0 one at every output point."""
    from conftest import ROOT
    spec = elgen.load_spec(ROOT / "specs" / "examples" / "mixed_fleet_2dof.toml")
    f2 = elgen.export_fmu(spec, "network", out=tmp_path / "m2.fmu")
    f3 = elgen.export_fmu(spec, "network", fmi_version=3, out=tmp_path / "m3.fmu")
    assert validate_fmu(str(f3.path)) == []
    shape = {v.name: tuple(v.shape or ()) for v in read_model_description(str(f3.path)).modelVariables}
    assert shape["m1"] == (spec.n,) and "l1_f4" in shape and "l1" not in shape
    a = simulate_fmu(str(f2.path), stop_time=1.0, output_interval=0.01)
    b = simulate_fmu(str(f3.path), stop_time=1.0, output_interval=0.01)
    q2 = np.stack([np.stack([a[f"q[{i},{k}]"] for k in (1, 2)], -1) for i in range(1, spec.n + 1)], 1)
    assert np.array_equal(q2, b["q"])
