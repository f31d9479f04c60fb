"""``make bench`` (python -m elgen.bench): speed of the compiled simulator (DESIGN.md §3).

Measures, in one process:
  1. Simulation 2 (30 s, rk4, h = 5e-5, 600 000 steps) with the compiled driver: wall time per run;
  2. the same algorithm in plain NumPy (elgen.sim.reference) on a shorter horizon: time per step, and
     the ratio to the compiled driver's time per step;
  3. cost per agent-step for n = 10, 100, 1 000, 10 000 followers on sparse random digraphs with a
     spanning tree from the leader (constant-gain controller, mixed trigger, rk4);
  4. cold (compile) and cached build time;
  5. a URDF agent (five UR5e arms, specs/examples/ur5e_constant_gain.toml): operations and evaluation
     time of q̈ with the Newton-Euler bias against the Christoffel product C(q, q̇) q̇ + g, and the 30 s run.
  6. dopri5's pay-off for Simulations 1 and 2: RHS evaluations, wall time and event-time error of
     rk4 (h = 5e-5) and dopri5 (the spec's tolerances) against a dopri5 reference at rtol 1e-12;
  7. the cold build of a 7-DOF Franka Panda (specs/agents/panda.urdf, tip panda_link8);
  8. the command line: `elgen --help` and `elgen simulate sim2_directed.toml --t-end 0.01` (default
     plots, warm cache), median of 5 fresh processes;
  9. five UR5e with MuJoCo as the plant: elgen cosim's C loop against MuJoCo's own stepping of plant.xml with
     τ held (bench/mujoco.py), and the Python loop.
Prints a table and writes JSON. Targets: (1) well under 1 s, (2) >= 100x, (3) flat within 1.5x from
n = 100 to n = 10 000, (4) cached well under 1 s, cold a few seconds,
(6) dopri5 at >= 10x fewer RHS evaluations for an equal or smaller event-time error, (7) <= 5 s,
(8) --help <= 0.3 s, the short simulation <= 1.0 s, (9) C loop <= 1.3x MuJoCo's own stepping.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ..shipped import data_dir
from .graphs import random_digraph_edges

DATA = data_dir()                      # specs/ in a source tree, elgen/data when installed
PAPER = DATA / "paper"
AGENTS = DATA / "agents"


def random_digraph_spec(n: int, seed: int = 1, extra_edges: int = 2):
    """n followers on random_digraph_edges."""
    import elgen
    rng = np.random.default_rng(seed)
    edges = random_digraph_edges(rng, n, extra_edges)
    data = {
        "name": "bench_random_digraph",
        "agent": {"file": str(AGENTS / "two_link.toml"), "parameters": {"g0": 0.0}},
        "network": {"edges": edges, "followers": n},
        "controller": {"kind": "constant_gain", "mu": 4.0},
        "trigger": {"kind": "mixed", "beta1": 0.6, "beta2": 0.6, "omega": {"scale": 1.8, "rate": 0.2}},
        "initial": {"leader": [0.5236, 1.0472], "q": rng.uniform(0.3, 0.9, (n, 2)).tolist(),
                    "dq": rng.uniform(-0.5, 0.5, (n, 2)).tolist()},
        "simulation": {"method": "rk4", "step": 5e-5, "output_step": 1e9},
    }
    return elgen.spec_from_dict(data, name="bench_random_digraph")


def best_of(fn, repeat: int) -> tuple[float, list[float]]:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), times


def run(out: Path, repeat: int = 3, numpy_horizon: float = 0.25, sizes=(10, 100, 1000, 10000),
        agent_steps: float = 4e6) -> dict:
    import elgen
    from ..sim.reference import NumpyModel, simulate_rk4
    results: dict = {"machine": {"python": platform.python_version(), "platform": platform.platform(),
                                 "cpus": os.cpu_count()}, "elgen_version": elgen.__version__}

    # 4. build times (first: a cold build into a fresh folder, then the cached one)
    spec2 = elgen.load_spec(PAPER / "sim2_directed.toml")
    with tempfile.TemporaryDirectory(prefix="elgen-bench-") as tmp:
        t0 = time.perf_counter()
        elgen.codegen(spec2, out=tmp)
        cold = time.perf_counter() - t0
        cached, cached_all = best_of(lambda: elgen.codegen(spec2, out=tmp), repeat)
    results["build"] = {"cold_s": cold, "cached_s": cached, "cached_runs_s": cached_all}

    # 1. Simulation 2, 30 s, rk4
    build = elgen.codegen(spec2)
    res = elgen.simulate(spec2, build=build)
    walls = [res.summary["wall_time_s"]]
    for _ in range(repeat - 1):
        walls.append(elgen.simulate(spec2, build=build).summary["wall_time_s"])
    steps = res.summary["steps"]
    c_wall = min(walls)
    results["sim2"] = {"t_end": 30.0, "h": 5e-5, "steps": steps, "wall_s": c_wall, "wall_runs_s": walls,
                       "per_step_us": c_wall / steps * 1e6, "events": res.summary["events"]["total"]}

    # 1b. the roofline: the same run by a hand-written C program (sim2_hand.c), timed in this run
    from .roofline import measure as measure_roofline
    results["roofline"] = measure_roofline(repeat=max(repeat, 9))

    # 2. plain NumPy, same algorithm, shorter horizon
    model = NumpyModel.from_agent(spec2.agent)
    n_np = int(round(numpy_horizon / 5e-5))
    np_wall, np_all = best_of(lambda: simulate_rk4(spec2, numpy_horizon, 5e-5, model), 1)
    ref = simulate_rk4(spec2, numpy_horizon, 5e-5, model)
    short = elgen.simulate(spec2, t_end=numpy_horizon, build=build)
    same_events = all(np.array_equal(a, b) for a, b in zip(short.event_steps(), ref.event_steps))
    results["numpy"] = {"t_end": numpy_horizon, "steps": n_np, "wall_s": np_wall, "per_step_us": np_wall / n_np * 1e6,
                        "speedup_per_step": (np_wall / n_np) / (c_wall / steps), "same_events_as_c": same_events}

    # 3. scaling with n
    scaling = []
    for n in sizes:
        spec = random_digraph_spec(n)
        nsteps = max(200, int(agent_steps / n))
        spec = spec.with_overrides({"simulation.t_end": nsteps * 5e-5})
        b = elgen.codegen(spec)
        wall = min(elgen.simulate(spec, build=b).summary["wall_time_s"] for _ in range(repeat))
        r = elgen.simulate(spec, build=b)
        wall = min(wall, r.summary["wall_time_s"])
        scaling.append({"n": n, "edges": spec.network.n_edges, "steps": nsteps, "wall_s": wall,
                        "per_agent_step_ns": wall / (nsteps * n) * 1e9,
                        "per_edge_agent_step_ns": wall / (nsteps * (n + spec.network.n_edges)) * 1e9,
                        "events": r.summary["events"]["total"], "status": r.status})
    results["scaling"] = scaling
    results["urdf"] = urdf_forward_dynamics(repeat)
    results["dopri5"] = [dopri5_payoff(PAPER / f"{name}.toml", repeat) for name in ("sim1_undirected", "sim2_directed")]
    results["panda"] = panda_build()
    results["cli"] = cli_timings()
    from .fleet import measure as measure_fleet
    results["mixed_fleet"] = {str(k): v for k, v in measure_fleet(quick=len(sizes) < 4).items()}
    results["mujoco"] = mujoco_line(quick=len(sizes) < 4)
    from .threads import measure as measure_threads
    results["simd_threads"] = measure_threads(quick=len(sizes) < 4, repeat=repeat)
    from .fleet import fleet_spec
    from .libm_floor import measure as measure_floor        # what no bit-identical form can go below
    fleet_fns = elgen.codegen(fleet_spec(results["simd_threads"]["fleets"][0]["n"], "two_link")).meta["fast_path"]
    results["libm_floor"] = measure_floor(
        results["simd_threads"]["fleets"], {"hand_s": results["roofline"]["hand_s"], "steps": steps, "agents": spec2.n},
        fleet_fns["simd"]["functions"], build.meta["fast_path"]["simd"]["functions"])
    per = {s["n"]: s["per_agent_step_ns"] for s in scaling}
    big = [per[n] for n in per if n >= 100]
    results["targets"] = {
        "sim2_under_1s": c_wall < 1.0,
        "numpy_ratio_at_least_100": results["numpy"]["speedup_per_step"] >= 100,
        "flat_100_to_10000_within_1.5x": (max(big) / min(big) <= 1.5) if len(big) >= 2 else None,
        "flatness_ratio": max(big) / min(big) if len(big) >= 2 else None,
        "cached_build_under_1s": cached < 1.0,
        "roofline_within_0.7x": results["roofline"]["ratio"] <= 0.7 and results["roofline"]["same_events"],
        "fleets_simd_within_0.4x_of_scalar": all(r["simd_over_scalar"] <= 0.4 and r["same_runs"]
                                                 for r in results["simd_threads"]["fleets"]),
        "fleets_vector_math_within_0.4x_of_scalar": all(r["vector_over_scalar"] <= 0.4
                                                        for r in results["simd_threads"]["fleets"]),
        "roofline_vector_math_within_0.7x": results["roofline"]["vector_ratio"] <= 0.7,
        "two_threads_1.7x_at_largest_fleet": results["simd_threads"]["fleets"][-1]["two_threads_speedup"] >= 1.7,
        "dopri5_10x_fewer_rhs_no_larger_error": all(d["rhs_ratio"] >= 10 and d["dopri5"]["event_error_s"]
                                                    <= d["rk4"]["event_error_s"] for d in results["dopri5"]),
        "panda_cold_build_under_5s": results["panda"]["cold_s"] <= 5.0,
        "help_under_0.3s": results["cli"]["help_s"] <= 0.3,
        "short_simulate_under_1s": results["cli"]["simulate_s"] <= 1.0,
        "mujoco_c_loop_within_1.3x": (results["mujoco"]["c_over_mujoco"] <= 1.3
                                      and results["mujoco"]["loop"] == "c") if "c_over_mujoco" in results["mujoco"]
                                     else None,
    }
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench.json").write_text(json.dumps(results, indent=2) + "\n")
    return results


def mujoco_line(quick: bool = False) -> dict:
    """Five UR5e in MuJoCo: elgen's C loop and Python loop against MuJoCo's own stepping (bench/mujoco.py)."""
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return {"skipped": "the mujoco package is not installed"}
    from ..cosim.mujoco_loop import LoopUnavailable
    from .mujoco import measure
    try:
        return measure(t_end=0.5 if quick else 3.0)
    except LoopUnavailable as exc:
        return {"skipped": f"the MuJoCo C loop is not available: {exc}"}


def urdf_forward_dynamics(repeat: int, n_states: int = 20000) -> dict:
    """q̈ of a 6-DOF URDF agent two ways, evaluated by CasADi's virtual machine on the same states."""
    import casadi as ca
    import elgen
    spec = elgen.load_spec(DATA / "examples" / "ur5e_constant_gain.toml")
    a = spec.agent
    christoffel = ca.solve(a.M_sx, a.tau_sx - ca.mtimes(a.C_sx, a.dq_sx) - a.g_sx)   # eq. el_dynamics_1
    f_old = ca.Function("qddot_christoffel", [a.q_sx, a.dq_sx, a.tau_sx, a.p_sx], [christoffel])
    rng = np.random.default_rng(0)
    args = [rng.uniform(-np.pi, np.pi, (a.dof, n_states)), rng.standard_normal((a.dof, n_states)),
            rng.standard_normal((a.dof, n_states)), np.tile(a.param_values[:, None], (1, n_states))]
    m_new, m_old = a.f_qddot.map(n_states), f_old.map(n_states)
    t_new, _ = best_of(lambda: m_new(*args), repeat)
    t_old, _ = best_of(lambda: m_old(*args), repeat)
    diff = float(np.abs(np.array(m_new(*args)) - np.array(m_old(*args))).max())
    res = elgen.simulate(spec)
    return {"dof": a.dof, "ops_newton_euler": a.f_qddot.n_instructions(), "ops_christoffel": f_old.n_instructions(),
            "eval_us_newton_euler": t_new / n_states * 1e6, "eval_us_christoffel": t_old / n_states * 1e6,
            "speedup": t_old / t_new, "max_abs_difference": diff, "ur5e_30s_wall_s": res.summary["wall_time_s"],
            "ur5e_steps": res.summary["steps"], "ur5e_events": res.summary["events"]["total"]}


def rhs_evaluations(summary: dict, n_event_instants: int) -> int:
    """Network RHS evaluations (each one per follower) of a run, from the driver's counters: rk4 4 per step;
    dopri5 6 per step attempt (``steps`` counts attempts, rejected ones included; the 7th stage is the next
    step's first, FSAL), plus the first derivative and the automatic first step's one at t = 0, plus one
    restart at each event instant (the held inputs change, the FSAL stage is recomputed)."""
    if summary["method"] == "rk4":
        return 4 * summary["steps"]
    return 6 * summary["steps"] + 2 + n_event_instants


def _event_log(res) -> list[tuple[float, int]]:
    return sorted(zip(np.asarray(res.events_time, float).tolist(), np.asarray(res.events_agent, int).tolist()))


def event_time_error(res, ref) -> tuple[float, int]:
    """(max |t - t_ref| over the events before the first differing one, how many matched): the logs in time
    order, compared event by event until the agents differ."""
    a, b = _event_log(res), _event_log(ref)
    worst, k = 0.0, 0
    for (ta, ia), (tb, ib) in zip(a, b):
        if ia != ib:
            break
        worst = max(worst, abs(ta - tb))
        k += 1
    return worst, k


def dopri5_payoff(path, repeat: int) -> dict:
    import elgen
    spec = elgen.load_spec(path)
    ref_spec = spec.with_overrides({"simulation.rtol": 1e-12, "simulation.atol": 1e-14,
                                    "simulation.event_tol": 1e-14})
    ref = elgen.simulate(ref_spec, method="dopri5")
    out = {"spec": spec.name, "t_end": spec.simulation.t_end, "reference": {
        "rtol": 1e-12, "atol": 1e-14, "steps": ref.summary["steps"], "events": ref.summary["events"]["total"]}}
    for method, s in (("rk4", spec), ("dopri5", spec)):
        runs = [elgen.simulate(s, method=method) for _ in range(repeat)]
        r = runs[0]
        err, matched = event_time_error(r, ref)
        instants = len(set(np.asarray(r.events_time, float)[np.asarray(r.events_time) > 0].tolist()))
        out[method] = {"steps": r.summary["steps"], "rejected": r.summary["rejected_steps"],
                       "rhs_evaluations": rhs_evaluations(r.summary, instants),
                       "wall_s": min(x.summary["wall_time_s"] for x in runs), "events": r.summary["events"]["total"],
                       "event_error_s": err, "events_matched": matched, "status": r.status,
                       "rtol": s.simulation.rtol if method == "dopri5" else None,
                       "h": s.simulation.step if method == "rk4" else None}
    out["rhs_ratio"] = out["rk4"]["rhs_evaluations"] / out["dopri5"]["rhs_evaluations"]
    return out


def panda_build(repeat: int = 3) -> dict:
    """Cold builds of the Franka Panda agent (two arms; model derivation, generation, compilation): ``repeat`` of
    them, each from a new spec into a new folder with the process's model cache, compiler probe and source digest
    cleared;
    ``cold_s`` is their median (one build's time moves with the machine's state by up to 1.8x)."""
    import importlib
    import statistics
    import elgen
    build_mod, compiler_mod, spec_mod = (importlib.import_module(f"elgen.{m}") for m in
                                         ("codegen.build", "codegen.compiler", "spec.spec"))
    n = 2
    data = {"name": "bench_panda",
            "agent": {"urdf": str(AGENTS / "panda.urdf"), "base": "panda_link0", "tip": "panda_link8",
                      "gravity": 0.0, "armature": 0.1},
            "network": {"edges": [[1, 0, 1.0], [2, 1, 1.0]], "followers": n},
            "controller": {"kind": "constant_gain", "mu": 4.0},
            "trigger": {"kind": "mixed", "beta1": 0.6, "beta2": 0.6, "omega": {"scale": 1.8, "rate": 0.2}},
            "initial": {"leader": [0.0, -0.5, 0.0, -2.0, 0.0, 1.5, 0.8],
                        "q": [[0.1, -0.4, 0.1, -1.9, 0.1, 1.6, 0.7], [-0.1, -0.6, -0.1, -2.1, -0.1, 1.4, 0.9]],
                        "dq": [[0.0] * 7, [0.1] * 7]},
            "simulation": {"method": "rk4", "step": 5e-5, "t_end": 1.0}}
    runs = []
    for k in range(max(1, repeat)):
        spec_mod._MODEL_CACHE.clear()
        compiler_mod._probe.cache_clear()
        build_mod._elgen_sources_digest.cache_clear()
        spec = elgen.spec_from_dict(data, name="bench_panda")
        with tempfile.TemporaryDirectory(prefix="elgen-bench-panda-") as tmp:
            t0 = time.perf_counter()
            model = spec.agent
            t_model = time.perf_counter() - t0
            b = elgen.codegen(spec, out=tmp)
            cold = time.perf_counter() - t0
            runs.append({"cold_s": cold, "model_s": t_model, "compile_s": b.meta["compile_time_s"]})
            if k == repeat - 1:
                res = elgen.simulate(spec, build=b)
                lines = {f: (b.folder / f).read_text().count("\n") for f in ("elgen_agent.c", "elgen_model.c")}
                meta = b.meta
    med = {key: statistics.median(r[key] for r in runs) for key in ("cold_s", "model_s", "compile_s")}
    return {"dof": model.dof, **med, "cold_runs_s": [r["cold_s"] for r in runs], "lines": lines,
            "model_cflags": [f for f in meta.get("model_cflags", []) if f.startswith("-O")],
            "lib_cflags": [f for f in meta.get("lib_cflags", []) if f.startswith("-O")],
            "run_1s_wall_s": res.summary["wall_time_s"], "status": res.status}


def cli_timings(repeat: int = 5) -> dict:
    """Median wall time of fresh `elgen` processes (this elgen, a warm build cache)."""
    import elgen
    env = dict(os.environ, PYTHONPATH=str(Path(elgen.__file__).resolve().parents[1]), MPLBACKEND="Agg")
    spec = str(PAPER / "sim2_directed.toml")
    with tempfile.TemporaryDirectory(prefix="elgen-bench-cli-") as tmp:
        cmds = {"help_s": ["--help"],
                "simulate_help_s": ["simulate", "--help"],
                "simulate_s": ["simulate", spec, "--t-end", "0.01", "--out", str(Path(tmp) / "run")],
                "simulate_no_plots_s": ["simulate", spec, "--t-end", "0.01", "--no-plots", "--out", str(Path(tmp) / "r2")]}
        subprocess.run([sys.executable, "-m", "elgen", *cmds["simulate_s"]], env=env, capture_output=True, check=True)
        out = {}
        for key, args in cmds.items():
            walls = []
            for _ in range(repeat):
                t0 = time.perf_counter()
                subprocess.run([sys.executable, "-m", "elgen", *args], env=env, capture_output=True, check=True)
                walls.append(time.perf_counter() - t0)
            out[key] = statistics.median(walls)
            out[key.replace("_s", "_runs_s")] = walls
    return out


def print_table(r: dict) -> None:
    from tabulate import tabulate
    rows = [
        ["Sim 2, 30 s rk4 (600k steps), compiled", f"{r['sim2']['wall_s']:.3f} s",
         f"{r['sim2']['per_step_us']:.3f} us/step", "target < 1 s"],
        [f"same algorithm, plain NumPy ({r['numpy']['t_end']:g} s)", f"{r['numpy']['wall_s']:.3f} s",
         f"{r['numpy']['per_step_us']:.1f} us/step",
         f"speed-up {r['numpy']['speedup_per_step']:.0f}x (target >= 100x); same events: "
         f"{r['numpy']['same_events_as_c']}"],
        ["build, cold (generate + compile)", f"{r['build']['cold_s']:.2f} s", "", "target: a few s"],
        ["build, cached", f"{r['build']['cached_s']:.3f} s", "", "target < 1 s"],
    ]
    print(tabulate(rows, headers=["benchmark", "time", "per step", "note"], tablefmt="simple"))
    rf = r["roofline"]
    print(f"roofline: Sim 2, 30 s rk4 by elgen {rf['elgen_s']:.3f} s ({rf['form']}), by the hand-written C program "
          f"(sim2_hand.c, same compiler and flags) {rf['hand_s']:.3f} s: elgen / hand-written = {rf['ratio']:.2f} "
          f"(target <= 0.7); the scalar fast path {rf['scalar_s']:.3f} s ({rf['scalar_ratio']:.2f}); with vector math "
          f"{rf['vector_s']:.3f} s ({rf['vector_ratio']:.2f}, not bit-identical: {rf['vector_events']} events); events "
          f"{rf['events_elgen']} and {rf['events_hand']}, the same: {rf['same_events']}, final states differ by "
          f"{rf['max_final_state_difference']:.1e}")
    print()
    rows = [[s["n"], s["edges"], s["steps"], f"{s['wall_s']:.3f}", f"{s['per_agent_step_ns']:.1f}",
             f"{s['per_edge_agent_step_ns']:.1f}", s["events"], s["status"]] for s in r["scaling"]]
    print(tabulate(rows, headers=["n", "|E|", "steps", "wall (s)", "ns / agent-step", "ns / (n+|E|)-step",
                                  "events", "status"], tablefmt="simple"))
    u = r["urdf"]
    print(f"\nURDF agent ({u['dof']} DOF, UR5e): q̈ with the Newton-Euler bias {u['ops_newton_euler']} operations, "
          f"{u['eval_us_newton_euler']:.2f} us; with the Christoffel product {u['ops_christoffel']} operations, "
          f"{u['eval_us_christoffel']:.2f} us: {u['speedup']:.1f}x faster (max |difference| {u['max_abs_difference']:.1e}); "
          f"five arms, 30 s rk4 ({u['ur5e_steps']} steps): {u['ur5e_30s_wall_s']:.2f} s")
    rows = []
    for d in r["dopri5"]:
        for m in ("rk4", "dopri5"):
            x = d[m]
            rows.append([d["spec"], m + (f" h = {x['h']:g}" if x["h"] else f" rtol {x['rtol']:g}"), x["steps"],
                         x["rejected"], x["rhs_evaluations"], f"{x['wall_s']:.3f}", x["events"],
                         f"{x['event_error_s']:.2e}", x["events_matched"]])
        rows.append([d["spec"], "  rk4 / dopri5 RHS evaluations", "", "", f"{d['rhs_ratio']:.0f}x", "", "", "", ""])
    print()
    print(tabulate(rows, headers=["spec (30 s)", "method", "steps", "rejected", "RHS evals", "wall (s)", "events",
                                  "event-time error (s)", "events matched"], tablefmt="simple"))
    print("(reference: dopri5 at rtol 1e-12, atol 1e-14; error: max |t - t_ref| before the first differing event)")
    pa = r["panda"]
    print(f"\nFranka Panda ({pa['dof']} DOF) cold build: {pa['cold_s']:.2f} s, the median of "
          f"{', '.join(f'{x:.2f}' for x in pa.get('cold_runs_s', [pa['cold_s']]))} (model {pa['model_s']:.2f} s, compile "
          f"{pa['compile_s']:.2f} s; elgen_agent.c {pa['lines']['elgen_agent.c']} lines at "
          f"{' '.join(pa['lib_cflags']) or '?'}, elgen_model.c "
          f"{pa['lines']['elgen_model.c']} lines at {' '.join(pa['model_cflags']) or '?'}); target <= 5 s")
    c = r["cli"]
    print(f"command line (median of 5): elgen --help {c['help_s']:.3f} s (target <= 0.3 s), elgen simulate --help "
          f"{c['simulate_help_s']:.3f} s, elgen simulate sim2 --t-end 0.01 {c['simulate_s']:.3f} s with its plots "
          f"(target <= 1.0 s), {c['simulate_no_plots_s']:.3f} s without")
    from .fleet import table as fleet_table
    mf = {(int(k) if k.isdigit() else k): v for k, v in r["mixed_fleet"].items()}
    print("\n" + "\n".join(fleet_table(mf)))
    from .threads import table as threads_table
    print("\n" + "\n".join(threads_table(r["simd_threads"])))
    if "libm_floor" in r:
        from .libm_floor import table as floor_table
        print("\n".join(floor_table(r["libm_floor"])))
    from .mujoco import line as mujoco_text
    mj = r["mujoco"]
    print("\n" + (mujoco_text(mj) if "skipped" not in mj else f"MuJoCo plant: skipped ({mj['skipped']})"))
    t = r["targets"]
    print(f"\nflatness n = 100 .. 10 000: max/min = {t['flatness_ratio']:.2f} (target <= 1.5)")
    print("targets: " + ", ".join(f"{k}: {'yes' if v else 'no'}" for k, v in t.items() if isinstance(v, bool)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m elgen.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="bench_out", help="folder for bench.json (default bench_out)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="smaller sizes (a smoke run)")
    a = ap.parse_args(argv)
    kw = {"sizes": (10, 100, 1000), "agent_steps": 4e5, "numpy_horizon": 0.05} if a.quick else {}
    r = run(Path(a.out), repeat=a.repeat, **kw)
    print_table(r)
    print(f"\nwritten {Path(a.out) / 'bench.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
