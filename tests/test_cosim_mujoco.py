"""MuJoCo as the plant (elgen cosim --plant mujoco), each follower driven by the controller API."""
from __future__ import annotations

import json

import numpy as np
import pytest

import elgen
from conftest import AGENTS, PAPER, ROOT, write_spec

mujoco = pytest.importorskip("mujoco")

UR5E = ROOT / "specs" / "examples" / "ur5e_constant_gain.toml"


def _events(res):
    return sorted(zip(res.events_step.tolist(), res.events_agent.tolist()))


def _first_difference(a, b):
    return next((k for k, (x, y) in enumerate(zip(a, b)) if x != y), min(len(a), len(b)))


@pytest.fixture(scope="module")
def ur5e_runs():
    spec = elgen.load_spec(UR5E)
    b = elgen.codegen(spec)
    T = 3.0
    return spec, elgen.cosim(spec, t_end=T, build=b), elgen.simulate(spec, method="rk4", t_end=T, build=b)


def test_mujoco_mass_matrix_equals_elgen_model(ur5e_runs):
    spec, mj, _ = ur5e_runs
    reg = mj.summary["inertia_regularization"]
    assert reg["bodies"] == [] and reg["M_difference"]["max_rel"] < 1e-13


def test_five_ur5e_in_mujoco_agree_with_elgen_plant(ur5e_runs):
    """Same events up to the first divergence; the trajectories agree within 1e-8 over the first second and
    before that divergence (rounding differences of the two plants, 1e-19 per step, are amplified by the
    event-triggered loop: about 1e-13 at 1 s, 1e-9 at 1.5 s); event totals within 5 %."""
    spec, mj, ref = ur5e_runs
    assert mj.status == "ok" and mj.summary["plant"] == "mujoco"
    a, b = _events(mj), _events(ref)
    k = _first_difference(a, b)
    h = spec.simulation.step
    t_div = min(a[k][0] if k < len(a) else np.inf, b[k][0] if k < len(b) else np.inf) * h
    assert t_div > 1.0
    assert mj.x.shape == ref.x.shape and np.allclose(mj.t, ref.t, rtol=0, atol=1e-12)
    window = mj.t <= min(1.0, t_div)
    assert np.abs(mj.x[window] - ref.x[window]).max() <= 1e-8
    e_mj, e_ref = mj.summary["events"]["total"], ref.summary["events"]["total"]
    assert abs(e_mj - e_ref) <= 0.05 * e_ref
    # towards consensus as on elgen's plant
    err = lambda r: np.linalg.norm(r.q - r.q0, axis=2).max(axis=1)
    assert err(mj)[-1] < 0.9 * err(mj)[0]
    assert abs(err(mj)[-1] - err(ref)[-1]) < 1e-3


@pytest.mark.slow
def test_five_ur5e_reach_consensus_in_mujoco():
    """60 s: the followers' errors fall by two orders of magnitude in MuJoCo as on elgen's own plant."""
    spec = elgen.load_spec(UR5E)
    mj = elgen.cosim(spec, t_end=60.0)
    ref = elgen.simulate(spec, method="rk4", t_end=60.0)
    err = lambda r: np.linalg.norm(r.q - r.q0, axis=2).max(axis=1)
    assert mj.status == "ok" and err(mj)[-1] < 1e-2 * err(mj)[0]
    assert abs(mj.summary["events"]["total"] - ref.summary["events"]["total"]) <= 0.05 * ref.summary["events"]["total"]


def two_link_urdf_spec(tmp_path):
    return write_spec(tmp_path, f"""
name = "two_link_urdf"
[agent]
urdf = "{AGENTS / 'two_link_planar.urdf'}"
gravity = 0.0
[network]
laplacian = [[0, 0, 0], [-1, 2, -1], [0, -1, 1]]
[controller]
kind = "constant_gain"
mu = 4.0
[trigger]
kind = "mixed"
beta1 = 0.6
beta2 = 0.6
omega = {{ scale = 1.8, rate = 0.2 }}
[initial]
leader = ["pi/6", "pi/3"]
q = [["pi/5", "pi/6"], ["pi/6", "pi/4"]]
dq = [[0.8, 0.2], [-0.2, 0.3]]
[simulation]
t_end = 1.0
""")


def test_two_link_point_masses_run_with_regularised_inertia(tmp_path):
    """MuJoCo refuses the paper arm's point masses; with ε added to each principal inertia about the centre of
    mass, M changes by ε·[[2, 1], [1, 1]] for this planar arm (both links turn about y): max |ΔM| = 2ε."""
    spec_path = two_link_urdf_spec(tmp_path)
    eps = 1e-9
    spec = elgen.load_spec(spec_path)
    mj = elgen.cosim(spec, regularize=eps)
    reg = mj.summary["inertia_regularization"]
    assert mj.status == "ok" and len(reg["bodies"]) == 4 and reg["added"] == eps
    assert reg["M_difference"]["max_abs"] == pytest.approx(2 * eps, rel=1e-4)
    ref = elgen.simulate(spec, method="rk4")
    assert _events(mj)[:8] == _events(ref)[:8]
    assert np.abs(mj.x - ref.x).max() < 1e-6


def test_cli_cosim_writes_a_run_folder_verify_reads(cli, tmp_path):
    out = tmp_path / "run"
    r = cli("cosim", two_link_urdf_spec(tmp_path), "--t-end", "0.5", "--out", out)
    assert r.code == 0, r
    s = json.loads((out / "summary.json").read_text())
    assert s["plant"] == "mujoco" and s["mujoco_version"] == mujoco.__version__ and s["loop"] == "c"
    assert "C loop" in r.out and (out / "plant.xml").read_text().startswith("<mujoco model=")
    assert (out / "trajectory.npz").is_file() and (out / "events.csv").read_text().startswith("agent,time,step")
    assert list(out.glob("*.png")) and "regularisation: 4 bodies" in r.out
    v = cli("verify", out, "--no-search", "--json")
    assert v.code in (0, 1) and "Traceback" not in v.err, v


def test_cli_cosim_refuses_an_expression_agent_and_bad_regularisation(cli, tmp_path):
    r = cli("cosim", PAPER / "sim2_directed.toml", "--out", tmp_path / "r")
    assert r.code == 2 and "key 'agent'" in r.err and "URDF" in r.err and "Traceback" not in r.err
    r = cli("cosim", UR5E, "--regularize", "0", "--out", tmp_path / "r")
    assert r.code == 2 and "--regularize" in r.err
    assert not (tmp_path / "r").exists()


# -- the C loop (elgen/cosim/csrc/elgen_mjloop.c) ---------------------------------------------------------------
def _same(a, b) -> bool:
    eq = lambda u, v: np.array_equal(u, v, equal_nan=True)   # noqa: E731
    return all(eq(getattr(a, f), getattr(b, f)) for f in ("t", "x", "tau", "memory", "events_time", "events_agent",
                                                          "events_step", "x_final", "tau_final", "memory_final"))


def test_c_loop_equals_the_python_loop_bit_for_bit(ur5e_runs):
    spec, _, _ = ur5e_runs
    b = elgen.codegen(spec)
    c = elgen.cosim(spec, t_end=0.5, build=b, loop="c")
    py = elgen.cosim(spec, t_end=0.5, build=b, loop="python")
    assert c.summary["loop"] == "c" and py.summary["loop"] == "python"
    assert len(c.events_time) > 50 and _same(c, py)
    assert c.summary["steps"] == py.summary["steps"] == 10000


def test_c_loop_with_controller_states_and_periodic_triggers(tmp_path):
    """The variable-gain controller (μ_i integrated by the controller API), triggers every 4th step: the C loop's
    samples of μ_i, memories and events equal the Python loop's."""
    spec = elgen.load_spec(two_link_urdf_spec(tmp_path), {
        "controller": {"kind": "variable_gain", "alpha": 1.0, "mu0": 4.0},
        "trigger": {"kind": "mixed", "beta": 0.1, "omega": {"scale": 1e-3, "rate": 0.2}, "period": 2e-4}})
    c = elgen.cosim(spec, t_end=0.5, loop="c")
    py = elgen.cosim(spec, t_end=0.5, loop="python")
    assert c.x.shape[2] == 5 and np.all(np.diff(c.x[:, :, 4], axis=0) >= 0)     # μ_i grows (μ̇ = α‖q̇‖²)
    assert np.all(c.events_step % 4 == 0) and len(c.events_time) > 20 and _same(c, py)


def test_c_loop_stops_as_the_python_loop_on_divergence(tmp_path):
    spec = elgen.load_spec(two_link_urdf_spec(tmp_path), ["simulation.divergence_bound=0.9"])   # dq grows past it
    c = elgen.cosim(spec, t_end=1.0, loop="c")
    py = elgen.cosim(spec, t_end=1.0, loop="python")
    assert c.status == py.status == "diverged" and c.summary["message"] == py.summary["message"]
    assert c.summary["status_time"] == py.summary["status_time"] and _same(c, py)


def test_run_folder_holds_the_mujoco_model_that_ran(ur5e_runs, tmp_path):
    """plant.xml loads in MuJoCo to the model the run used, number for number, and its steps are the same."""
    spec, mj, _ = ur5e_runs
    folder = mj.save(tmp_path / "run", plots="none")
    from elgen.cosim.mujoco_plant import build_plant
    ran = build_plant(spec, spec.simulation.step)
    loaded = mujoco.MjModel.from_xml_path(str(folder / "plant.xml"))
    for f in ("body_mass", "body_inertia", "body_ipos", "body_iquat", "body_pos", "body_quat", "jnt_axis",
              "dof_armature", "dof_damping"):
        assert np.array_equal(getattr(loaded, f), getattr(ran.model, f)), f
    assert loaded.opt.timestep == spec.simulation.step and loaded.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    d1, d2 = mujoco.MjData(loaded), ran.data
    rng = np.random.default_rng(1)
    d1.qpos[:] = d2.qpos[:] = rng.uniform(-2, 2, loaded.nq)
    d1.qfrc_applied[:] = d2.qfrc_applied[:] = rng.uniform(-5, 5, loaded.nv)
    for _ in range(200):
        mujoco.mj_step(loaded, d1)
        mujoco.mj_step(ran.model, d2)
    assert np.array_equal(d1.qpos, d2.qpos) and np.array_equal(d1.qvel, d2.qvel)


def test_without_mujoco_headers_the_python_loop_runs_after_one_line(cli, tmp_path, monkeypatch):
    monkeypatch.setenv("ELGEN_MUJOCO_DIR", str(tmp_path / "no_mujoco_here"))
    out = tmp_path / "run"
    r = cli("cosim", two_link_urdf_spec(tmp_path), "--t-end", "0.05", "--out", out, "--no-plots")
    assert r.code == 0, r
    lines = [ln for ln in r.err.splitlines() if "C loop" in ln]
    assert len(lines) == 1 and "mujoco.h not found" in lines[0] and "from Python" in lines[0]
    s = json.loads((out / "summary.json").read_text())
    assert s["loop"] == "python" and "mujoco.h not found" in s["loop_note"] and (out / "plant.xml").is_file()
    r = cli("cosim", two_link_urdf_spec(tmp_path), "--t-end", "0.05", "--out", tmp_path / "r2", "--loop", "c")
    assert r.code == 2 and "'--loop'" in r.err and "mujoco.h not found" in r.err and "Traceback" not in r.err


def test_headers_of_another_mujoco_version_are_refused(tmp_path, monkeypatch):
    from elgen.cosim.mujoco_loop import LoopUnavailable, find_mujoco
    inc = tmp_path / "include" / "mujoco"
    inc.mkdir(parents=True)
    (inc / "mujoco.h").write_text("#define mjVERSION_HEADER 1\n")
    (tmp_path / "libmujoco.so.0.0.1").write_bytes(b"")
    monkeypatch.setenv("ELGEN_MUJOCO_DIR", str(tmp_path))
    with pytest.raises(LoopUnavailable, match="version 1"):
        find_mujoco()


def test_c_loop_saturation_and_peaks_equal_the_python_loop(tmp_path):
    spec = elgen.load_spec(two_link_urdf_spec(tmp_path), {"simulation.saturate": True, "agent.tau_max": [0.5, 0.3]})
    c = elgen.cosim(spec, t_end=0.5, loop="c")
    py = elgen.cosim(spec, t_end=0.5, loop="python")
    assert c.summary["saturation"]["time_saturated_total"] > 0
    assert c.summary["saturation"] == py.summary["saturation"] and c.summary["peak_input"] == py.summary["peak_input"]
    assert _same(c, py) and np.all(np.abs(c.tau) <= np.array([0.5, 0.3]) + 1e-15)
