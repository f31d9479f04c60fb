"""FMI 2.0 co-simulation FMUs (elgen fmu): validated by FMPy, simulated by FMPy's masters, rebuilt from
their sources by FMPy's compile helper, hosted by a C master under valgrind."""
from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import elgen
from conftest import PAPER, write_spec
from elgen.control import runtime_inputs

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from twolink_plant import neighbour_sums, plant_rhs  # noqa: E402

HOST_C = Path(__file__).parent / "csrc" / "fmu_host.c"


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("fmus")
    made = {}
    for name in ("sim2_directed", "sim3_adaptive", "sim1_undirected"):
        spec = elgen.load_spec(PAPER / f"{name}.toml")
        for kind in ("controller", "network"):
            made[name, kind] = elgen.export_fmu(spec, kind, out=out / f"{name}_{kind}.fmu")
    return made


@pytest.mark.parametrize("name", ["sim2_directed", "sim3_adaptive", "sim1_undirected"])
@pytest.mark.parametrize("kind", ["controller", "network"])
def test_fmpy_validates(fmus, name, kind):
    f = fmus[name, kind]
    assert validate_fmu(str(f.path)) == []
    md = read_model_description(str(f.path))
    assert md.fmiVersion == "2.0" and md.coSimulation.modelIdentifier == f.model_identifier
    names = {v.name for v in md.modelVariables}
    with zipfile.ZipFile(f.path) as zf:
        files = set(zf.namelist())
    assert f"binaries/linux64/{f.model_identifier}.so" in files and "modelDescription.xml" in files
    assert {"sources/elgen_fmu_all.c", "sources/fmi2Functions.h", "sources/elgen_agent.c"} <= files
    if kind == "controller":
        assert {"q[1]", "dq[2]", "sq[1]", "sv[2]", "tau[1]", "tau[2]", "event", "events", "m1", "d2"} <= names
        # tau depends on every input (direct feedthrough)
        inputs = [v for v in md.modelVariables if v.causality == "input"]
        tau1 = next(u for u in md.outputs if u.variable.name == "tau[1]")
        assert {d.name for d in tau1.dependencies} == {v.name for v in inputs}
    else:
        assert {"q[1,1]", "dq[5,2]", "tau[3,1]", "events[5]", "leader[1]", "q_init[2,1]"} <= names
    gains = {"sim2_directed": {"mu", "beta1", "beta2", "omega_scale", "omega_rate"},
             "sim1_undirected": {"alpha", "beta", "omega_scale", "omega_rate", "mu0"},
             "sim3_adaptive": {"alpha", "gamma", "omega_scale", "omega_rate", "K[1]", "Lambda[5]", "theta_hat0[5]"}}
    if kind == "controller":
        assert gains[name] <= names
    start = {v.name: v.start for v in md.modelVariables}
    if name == "sim2_directed" and kind == "controller":
        assert float(start["mu"]) == 4.0 and float(start["beta1"]) == 0.6 and float(start["m2"]) == 2.0


def _slaves(f, n, logger=None, logging=False):
    md = read_model_description(str(f.path))
    unz = extract(str(f.path))
    out = []
    for i in range(n):
        s = FMU2Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=f"follower{i + 1}")
        s.instantiate(loggingOn=logging, callbacks=None)
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        out.append(s)
    return md, {v.name: v.valueReference for v in md.modelVariables}, out


def test_controller_fmu_in_an_fmpy_master_loop_reproduces_simulate(fmus):
    """Five instances of the controller FMU (one per follower, in one process) driven by a master loop with
    a NumPy plant (RK4 at h, τ held over a step): the events of `elgen simulate` on Sim 2, step for step."""
    spec = elgen.load_spec(PAPER / "sim2_directed.toml")
    T, h, p = 0.3, spec.simulation.step, 2
    md, vr, fmu = _slaves(fmus["sim2_directed", "controller"], spec.n)
    ri = runtime_inputs(spec, elgen.codegen(spec).law)
    ins = [vr[f"{b}[{k + 1}]"] for b in ("q", "dq", "sq", "sv") for k in range(p)]
    outs = [vr[f"tau[{k + 1}]"] for k in range(p)]
    X, tau, events = ri.x0.copy(), np.zeros((spec.n, p)), []
    nsteps = int(round(T / h))
    csr = spec.network.csr()
    for k in range(nsteps + 1):
        if k > 0:
            k1 = plant_rhs(X, tau, ri.par)
            k2 = plant_rhs(X + 0.5 * h * k1, tau, ri.par)
            k3 = plant_rhs(X + 0.5 * h * k2, tau, ri.par)
            k4 = plant_rhs(X + h * k3, tau, ri.par)
            X = X + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        sq, sv = neighbour_sums(X[:, :p], X[:, p:], ri.q0, csr)
        for i, s in enumerate(fmu):
            s.setReal(ins, [*X[i, :p], *X[i, p:], *sq[i], *sv[i]])
            tau[i] = s.getReal(outs)
            assert list(s.getReal(outs)) == list(tau[i])          # reading again: the same, no new evaluation
            if s.getBoolean([vr["event"]])[0]:
                events.append((i, k))
            if k < nsteps:
                s.doStep(k * h, h)
    res = elgen.simulate(spec, method="rk4", t_end=T)
    ref = sorted(zip(res.events_agent.tolist(), res.events_step.tolist()), key=lambda e: (e[1], e[0]))
    assert len(ref) > spec.n and sorted(events, key=lambda e: (e[1], e[0])) == ref
    assert [s.getInteger([vr["events"]])[0] for s in fmu] == [len(e) for e in res.events]
    assert np.abs(X - res.x_final).max() < 1e-12
    for s in fmu:
        s.terminate()
        s.freeInstance()


def _q(result, n, p):
    return np.stack([np.stack([result[f"q[{i + 1},{k + 1}]"] for k in range(p)], -1) for i in range(n)], 1)


@pytest.mark.parametrize("name,t_end", [("sim2_directed", 30.0), ("sim3_adaptive", 3.0), ("sim1_undirected", 3.0)])
def test_network_fmu_through_simulate_fmu_equals_simulate(fmus, name, t_end):
    spec = elgen.load_spec(PAPER / f"{name}.toml")
    r = simulate_fmu(str(fmus[name, "network"].path), stop_time=t_end, output_interval=0.01)
    res = elgen.simulate(spec, method="rk4", t_end=t_end)
    q = _q(r, spec.n, spec.dof)
    assert q.shape == res.q.shape and np.allclose(r["time"], res.t, rtol=0, atol=1e-12)
    assert np.abs(q - res.q).max() <= 1e-12
    assert [int(r[f"events[{i + 1}]"][-1]) for i in range(spec.n)] == [len(e) for e in res.events]
    if name == "sim2_directed":
        assert sum(int(r[f"events[{i + 1}]"][-1]) for i in range(spec.n)) == 908 + spec.n


def test_network_fmu_rebuilt_from_sources_by_fmpy_gives_the_same_results(fmus, tmp_path):
    from fmpy.build import build_platform_binary
    f = fmus["sim2_directed", "network"]
    unz = tmp_path / "unzipped"
    with zipfile.ZipFile(f.path) as zf:
        zf.extractall(unz)
    shutil.rmtree(unz / "binaries")
    build_platform_binary(str(unz.resolve()))
    assert (unz / "binaries" / "linux64" / f"{f.model_identifier}.so").is_file()
    a = simulate_fmu(str(unz.resolve()), stop_time=3.0, output_interval=0.01)
    b = simulate_fmu(str(f.path), stop_time=3.0, output_interval=0.01)
    assert all(np.array_equal(a[nm], b[nm]) for nm in b.dtype.names)


def test_controller_fmu_non_finite_input_is_an_error_and_tau_stays_held(fmus):
    """A NaN input is refused where it is set (the value is not stored, the instance stays usable): the held
    input is unchanged and the next step runs from the last finite measurement."""
    md, vr, (s,) = _slaves(fmus["sim3_adaptive", "controller"], 1)
    ins = {k: vr[k] for k in ("q[1]", "q[2]", "dq[1]", "dq[2]", "sq[1]", "sq[2]", "sv[1]", "sv[2]")}
    s.setReal(list(ins.values()), [0.6, 0.5, 0.8, 0.2, 0.3, -0.2, 0.5, 0.1])
    tau0 = s.getReal([vr["tau[1]"], vr["tau[2]"]])
    s.doStep(0.0, 5e-5)
    tau1 = s.getReal([vr["tau[1]"], vr["tau[2]"]])
    with pytest.raises(FMICallException):
        s.setReal([vr["q[2]"]], [float("nan")])
    assert s.getReal([vr["q[2]"]]) == [0.5]                     # not stored
    assert s.getReal([vr["tau[1]"], vr["tau[2]"]]) == tau1 and tau1 == tau0   # the held input, unchanged
    s.doStep(5e-5, 5e-5)                                         # still usable
    s.freeInstance()


def test_network_fmu_step_not_a_multiple_of_h_is_an_error(fmus):
    md, vr, (s,) = _slaves(fmus["sim2_directed", "network"], 1)
    s.doStep(0.0, 1e-3)
    with pytest.raises(FMICallException):
        s.doStep(1e-3, 1.23e-4)
    s.freeInstance()


def test_fmi_reset_reruns_identically_and_logging_reaches_the_callback(fmus):
    f = fmus["sim2_directed", "network"]
    seen = []
    r1 = simulate_fmu(str(f.path), stop_time=2.0, output_interval=0.01, debug_logging=True,
                      logger=lambda *a: seen.append(a[-1]))
    assert any(b"events in" in (m if isinstance(m, bytes) else str(m).encode()) for m in seen)
    md, vr, (s,) = _slaves(f, 1)
    out = vr["q[1,1]"]
    first = []
    for k in range(200):
        s.doStep(k * 0.01, 0.01)
        first.append(s.getReal([out])[0])
    s.reset()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    again = []
    for k in range(200):
        s.doStep(k * 0.01, 0.01)
        again.append(s.getReal([out])[0])
    assert first == again and np.allclose(first, r1["q[1,1]"][1:201], rtol=0, atol=0)
    s.freeInstance()


def _host(tmp_path):
    exe = tmp_path / "fmu_host"
    inc = Path(fmpy.__file__).parent / "c-code"
    proc = subprocess.run(["gcc", "-O1", "-g", "-Wall", "-Wextra", "-Werror", f"-I{inc}", "-o", str(exe), str(HOST_C),
                           "-ldl"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return exe


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")
@pytest.mark.parametrize("kind", ["controller", "network"])
def test_two_instances_reset_and_free_without_leaks_under_valgrind(fmus, kind, tmp_path):
    f = fmus["sim2_directed", kind]
    unz = tmp_path / "u"
    with zipfile.ZipFile(f.path) as zf:
        zf.extractall(unz)
    so = unz / "binaries" / "linux64" / f"{f.model_identifier}.so"
    exe = _host(tmp_path)
    proc = subprocess.run(["valgrind", "--leak-check=full", "--errors-for-leak-kinds=definite,indirect",
                           "--error-exitcode=9", str(exe), str(so), f.guid, "40", "5e-05"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].split()[2:] == lines[1].split()[2:]      # the reset instance reran identically
    assert "ERROR SUMMARY: 0 errors" in proc.stderr


def test_cli_fmu_bad_inputs(cli, tmp_path):
    r = cli("fmu", PAPER / "sim2_directed.toml", "--agent", "7", "--out", tmp_path / "x.fmu")
    assert r.code == 2 and "1..5" in r.err and "Traceback" not in r.err
    r = cli("fmu", PAPER / "sim2_directed.toml", "--kind", "network", "--set", "simulation.output_step=1.23e-4",
            "--out", tmp_path / "y.fmu")
    assert r.code == 2 and "simulation.output_step" in r.err and "multiple" in r.err
    r = cli("fmu", PAPER / "sim2_directed.toml", "--out", tmp_path / "z.zip")
    assert r.code == 2 and ".fmu" in r.err
    assert not list(tmp_path.glob("*.fmu"))


def test_cli_fmu_writes_a_loadable_fmu(cli, tmp_path):
    r = cli("fmu", PAPER / "sim2_directed.toml", "--kind", "network", "--out", tmp_path / "net.fmu", "--json")
    assert r.code == 0, r
    assert validate_fmu(str(tmp_path / "net.fmu")) == []
    r = simulate_fmu(str(tmp_path / "net.fmu"), stop_time=0.5)
    assert r["time"][-1] == pytest.approx(0.5)
