"""FMU state (get, set, serialise) and the FMUs' defence (valid sets, bounded steps, the FMI state machine),
for the Co-Simulation kinds, driven by FMPy's FMU2Slave."""
from __future__ import annotations

import ctypes
import zipfile

import numpy as np
import pytest

import elgen
from conftest import PAPER

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmu_support import callbacks  # noqa: E402


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("fmus_state")
    made = {}
    for name, kind in (("sim2_directed", "controller"), ("sim2_directed", "network"), ("sim3_adaptive", "controller"),
                       ("sim1_undirected", "network")):
        spec = elgen.load_spec(PAPER / f"{name}.toml")
        made[name, kind] = elgen.export_fmu(spec, kind, out=out / f"{name}_{kind}.fmu")
    return made


def _slave(f, name="a", init=True, stop=None):
    md = read_model_description(str(f.path))
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(f.path)), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    s.instantiate(loggingOn=False, callbacks=callbacks())
    vr = {v.name: v.valueReference for v in md.modelVariables}
    if init:
        s.setupExperiment(startTime=0.0, stopTime=stop)
        s.enterInitializationMode()
        s.exitInitializationMode()
    return s, vr


def _inputs(t):
    """A smooth measurement the controller FMU sees (deterministic in t)."""
    return [0.6 + 0.3 * np.sin(30 * t), 0.5 - 2 * t, 8 * np.cos(20 * t), 0.2, 3 * np.cos(40 * t), -0.2 + 10 * t,
            5 * np.sin(25 * t), t]


def _run_controller(s, vr, k0, k1, h):
    ins = [vr[f"{b}[{k}]"] for b in ("q", "dq", "sq", "sv") for k in (1, 2)]
    out = []
    for k in range(k0, k1):
        s.setReal(ins, _inputs(k * h))
        out.append((*s.getReal([vr["tau[1]"], vr["tau[2]"]]), s.getInteger([vr["events"]])[0]))
        s.doStep(k * h, h)
    return out


@pytest.mark.parametrize("name", ["sim2_directed", "sim3_adaptive"])
def test_controller_state_save_restore_reruns_bit_identically(fmus, name):
    f = fmus[name, "controller"]
    h = 5e-5
    s, vr = _slave(f)
    _run_controller(s, vr, 0, 2000, h)
    st = s.getFMUstate()
    first = _run_controller(s, vr, 2000, 4000, h)
    s.setFMUstate(st)
    again = _run_controller(s, vr, 2000, 4000, h)
    assert first == again and first[-1][2] > 1                    # identical, and there were events
    # the serialised state, restored into another instance, continues the same way
    blob = s.serializeFMUstate(st)
    t, vr2 = _slave(f, "b")
    t.setFMUstate(t.deSerializeFMUstate(blob))
    assert _run_controller(t, vr2, 2000, 4000, h) == first
    s.freeFMUstate(st)
    s.freeInstance()
    t.freeInstance()


def _run_network(s, vr, n, k0, k1, dt=0.01):
    outs = [vr[f"q[{i},{k}]"] for i in range(1, n + 1) for k in (1, 2)] + [vr[f"tau[{i},1]"] for i in range(1, n + 1)]
    rows = []
    for k in range(k0, k1):
        s.doStep(k * dt, dt)
        rows.append((tuple(s.getReal(outs)), tuple(s.getInteger([vr[f"events[{i}]"] for i in range(1, n + 1)]))))
    return rows


@pytest.mark.parametrize("name", ["sim2_directed", "sim1_undirected"])
def test_network_rollback_reruns_bit_identically_and_equals_simulate(fmus, name):
    """Save at t1 = 1 s, run to t2 = 2 s, restore, rerun to t2: the same outputs bit for bit, and equal to
    elgen simulate's rk4 run at every point (an independent check that the restored run is the right one)."""
    spec = elgen.load_spec(PAPER / f"{name}.toml")
    s, vr = _slave(fmus[name, "network"])
    _run_network(s, vr, spec.n, 0, 100)
    st = s.getFMUstate()
    first = _run_network(s, vr, spec.n, 100, 200)
    s.setFMUstate(st)
    again = _run_network(s, vr, spec.n, 100, 200)
    assert first == again
    res = elgen.simulate(spec, method="rk4", t_end=2.0, overrides=["simulation.output_step=0.01"])
    q = np.array([r[0][:2 * spec.n] for r in again]).reshape(100, spec.n, 2)
    assert np.array_equal(q, res.q[101:201])
    assert list(again[-1][1]) == [len(e) for e in res.events]
    # a serialised state restored into a fresh instance continues the same way; the bytes round-trip
    blob = s.serializeFMUstate(st)
    t, vr2 = _slave(fmus[name, "network"], "b")
    st2 = t.deSerializeFMUstate(blob)
    assert t.serializeFMUstate(st2) == blob
    t.setFMUstate(st2)
    assert _run_network(t, vr2, spec.n, 100, 200) == first
    for x in (s, t):
        x.freeInstance()


def test_corrupted_or_foreign_states_are_refused_and_change_nothing(fmus, capsys):
    net, ctl = fmus["sim2_directed", "network"], fmus["sim2_directed", "controller"]
    s, vr = _slave(net)
    _run_network(s, vr, 5, 0, 50)
    st = s.getFMUstate()
    blob = bytearray(s.serializeFMUstate(st))
    ref = _run_network(s, vr, 5, 50, 60)
    s.setFMUstate(st)
    for bad in (blob[:-1], blob[:100], bytes(len(blob)), bytes(blob[:200]) + bytes([blob[200] ^ 1]) + bytes(blob[201:])):
        with pytest.raises(FMICallException):
            s.deSerializeFMUstate(bytes(bad))
    c, _ = _slave(ctl, "c")
    with pytest.raises(FMICallException):                       # another FMU's state
        c.deSerializeFMUstate(bytes(blob))
    assert "corrupted" in capsys.readouterr().out
    assert _run_network(s, vr, 5, 50, 60) == ref                # nothing changed
    s.freeInstance()
    c.freeInstance()


def test_rollback_after_an_error_recovers(fmus, capsys):
    """An evaluation that fails (a trigger of 1e308-sized measurements is not finite) puts the instance in the
    error state; fmi2SetFMUstate brings back the saved state and the run continues as it would have."""
    f = fmus["sim3_adaptive", "controller"]
    h = 5e-5
    s, vr = _slave(f)
    _run_controller(s, vr, 0, 100, h)
    st = s.getFMUstate()
    ref = _run_controller(s, vr, 100, 200, h)
    s.setFMUstate(st)
    ins = [vr[f"{b}[{k}]"] for b in ("q", "dq", "sq", "sv") for k in (1, 2)]
    s.setReal(ins, [1e308] * 8)
    with pytest.raises(FMICallException):
        s.getReal([vr["tau[1]"]])
    with pytest.raises(FMICallException):
        s.doStep(100 * h, h)                                     # the error state
    assert "not allowed in error" in capsys.readouterr().out
    s.setFMUstate(st)
    assert _run_controller(s, vr, 100, 200, h) == ref
    s.freeInstance()


# ---- defence -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name,var,value,words", [
    ("sim2_directed", "mu", -1.0, ("mu = -1", "positive", "controller.mu")),
    ("sim2_directed", "beta1", -0.1, ("beta1 = -0.1", "non-negative", "trigger.beta1")),
    ("sim2_directed", "omega_rate", 0.0, ("omega_rate = 0", "positive", "trigger.omega.rate")),
    ("sim2_directed", "m2", float("nan"), ("m2 = nan", "finite")),
    ("sim3_adaptive", "gamma", 1.0, ("gamma = 1", "strictly between 0 and 1", "trigger.gamma")),
    ("sim3_adaptive", "alpha", float("inf"), ("alpha = inf", "positive")),
])
def test_parameters_outside_their_valid_set_are_refused(fmus, capsys, name, var, value, words):
    s, vr = _slave(fmus[name, "controller"], init=False)
    s.setupExperiment(startTime=0.0)
    start = s.getReal([vr[var]])
    with pytest.raises(FMICallException):
        s.setReal([vr[var]], [value])
    msg = capsys.readouterr().out
    assert all(w in msg for w in words), msg
    assert s.getReal([vr[var]]) == start                          # not set
    s.enterInitializationMode()
    s.exitInitializationMode()                                    # the start values still build the model
    s.freeInstance()


def test_boundary_values_of_the_valid_sets_are_accepted(fmus):
    s, vr = _slave(fmus["sim2_directed", "controller"], init=False)
    s.setupExperiment(startTime=0.0)
    s.setReal([vr["beta1"], vr["beta2"]], [0.0, 0.0])              # non-negative: 0 is allowed
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.freeInstance()


def test_a_matrix_gain_that_is_not_positive_definite_fails_initialization(fmus, capsys):
    s, vr = _slave(fmus["sim3_adaptive", "controller"], init=False)
    s.setupExperiment(startTime=0.0)
    s.setReal([vr["K[1]"]], [-2.0])                               # finite: accepted as a value
    s.enterInitializationMode()
    with pytest.raises(FMICallException):
        s.exitInitializationMode()
    assert "K of follower 1 is not positive definite" in capsys.readouterr().out
    with pytest.raises(FMICallException):
        s.doStep(0.0, 5e-5)
    s.reset()                                                     # reset leaves the error state
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.doStep(0.0, 5e-5)
    s.freeInstance()


def test_max_internal_steps_bounds_one_communication_step(fmus, capsys):
    f = fmus["sim2_directed", "network"]
    md = read_model_description(str(f.path))
    mis = next(v for v in md.modelVariables if v.name == "max_internal_steps")
    assert mis.type == "Integer" and mis.causality == "parameter" and int(mis.start) == 10_000_000
    s, vr = _slave(f)
    with pytest.raises(FMICallException):                         # 2e13 rk4 steps: refused at once
        s.doStep(0.0, 1e9)
    assert "max_internal_steps = 10000000" in capsys.readouterr().out
    s.doStep(0.0, 0.01)                                           # refused, not failed: still in step mode
    s.freeInstance()
    s, vr = _slave(f, init=False)
    s.setupExperiment(startTime=0.0)
    with pytest.raises(FMICallException):
        s.setInteger([vr["max_internal_steps"]], [0])
    s.setInteger([vr["max_internal_steps"]], [100])
    s.enterInitializationMode()
    s.exitInitializationMode()
    with pytest.raises(FMICallException):                         # 200 steps of h = 5e-5
        s.doStep(0.0, 0.01)
    s.doStep(0.0, 0.005)                                          # 100 steps
    assert s.getInteger([vr["events[1]"]])[0] >= 1
    s.freeInstance()


def test_state_machine_violations_are_errors(fmus, capsys):
    f = fmus["sim2_directed", "network"]
    s, vr = _slave(f, init=False)
    for call in (lambda: s.doStep(0.0, 0.01), lambda: s.exitInitializationMode(), lambda: s.terminate()):
        with pytest.raises(FMICallException):
            call()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    for call in (lambda: s.enterInitializationMode(), lambda: s.setupExperiment(startTime=0.0)):
        with pytest.raises(FMICallException):
            call()
    s.exitInitializationMode()
    for call in (lambda: s.setReal([vr["mu"]], [5.0]),             # a parameter after initialization
                 lambda: s.setReal([vr["q[1,1]"]], [0.0]),         # an output
                 lambda: s.setReal([10 ** 6], [0.0]),              # no such variable
                 lambda: s.doStep(0.5, 0.01),                      # not the current time
                 lambda: s.doStep(0.0, -0.01)):
        with pytest.raises(FMICallException):
            call()
    assert s.dll.fmi2EnterEventMode(ctypes.c_void_p(s.component)) == 3   # a Model Exchange function: fmi2Error
    out = capsys.readouterr().out
    for words in ("fmi2DoStep is not allowed in instantiated", "fixed after initialization", "is an output",
                  "unknown Real value reference", "this is a Co-Simulation FMU"):
        assert words in out, (words, out)
    s.doStep(0.0, 0.01)                                           # the instance is still usable
    s.terminate()
    with pytest.raises(FMICallException):
        s.doStep(0.01, 0.01)
    s.freeInstance()


def test_fmu_sources_compile_without_warnings(fmus, tmp_path):
    """The FMU's unity file with -Wall -Wextra -Wshadow: no warning in the FMU layer (values, state, models,
    FMI 2.0 layer) nor in the driver (CasADi's generated functions leave parameters unused: that warning alone
    is off; elgen_controller.c, not part of this layer, has a maybe-uninitialized false positive when inlined)."""
    import subprocess
    from elgen.codegen.compiler import CFLAGS
    for key in (("sim2_directed", "controller"), ("sim1_undirected", "network")):
        unz = tmp_path / "_".join(key)
        with zipfile.ZipFile(fmus[key].path) as zf:
            zf.extractall(unz)
        proc = subprocess.run(["gcc", *CFLAGS, "-Wall", "-Wextra", "-Wshadow", "-Wno-unused-parameter",
                               "-c", "sources/elgen_fmu_all.c", "-o", "/dev/null"], cwd=unz, capture_output=True,
                              text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
        ours = [ln for ln in proc.stderr.splitlines() if "warning:" in ln and
                ln.split(":")[0].rsplit("/", 1)[-1] not in ("elgen_controller.c", "elgen_agent.c")]
        assert not ours, proc.stderr


def test_an_edit_of_the_fmu_layer_is_a_new_binary(tmp_path, monkeypatch):
    """The GUID and the binary cache's key cover the FMU layer's own C sources: an edited layer is compiled
    again, never an old binary reused (found by the call-sequence fuzz)."""
    import elgen.fmu.export as ex
    spec = elgen.load_spec(PAPER / "sim2_directed.toml")
    a = elgen.export_fmu(spec, "controller", out=tmp_path / "a.fmu")
    real = ex._fmu_source
    monkeypatch.setattr(ex, "_fmu_source", lambda name: real(name) + ("\n/* edited */\n" if name == "elgen_fmi2.c"
                                                                       else ""))
    b = elgen.export_fmu(spec, "controller", out=tmp_path / "b.fmu")
    assert a.guid != b.guid
    with zipfile.ZipFile(b.path) as zf:
        assert "/* edited */" in zf.read("sources/elgen_fmi2.c").decode()
