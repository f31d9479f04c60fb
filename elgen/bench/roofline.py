"""The roofline line of ``make bench``: Simulation 2 (30 s, rk4 at h = 5e-5) by elgen's generated path (the default
form, and the scalar fast path) against
the hand-written C program ``sim2_hand.c``, compiled with the same compiler and flags, timed in the same run
(best of ``repeat`` each, interleaved), with their events and final states compared."""
from __future__ import annotations

import ctypes
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "sim2_hand.c"


def _paper_dir() -> Path:
    from ..shipped import paper_dir
    return paper_dir()


def load_hand(folder: Path):
    from ..codegen.compiler import find_compiler
    cc = find_compiler()
    lib = folder / "libsim2_hand.so"
    cc.compile_shared([str(SOURCE)], str(lib), str(folder))
    dll = ctypes.CDLL(str(lib))
    f = dll.elgen_sim2_hand
    P_d, P_l = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_long)
    f.argtypes = [ctypes.c_double, ctypes.c_double, ctypes.c_long, P_d, ctypes.c_long, P_l, P_l, ctypes.c_long,
                  P_d, P_d]
    f.restype = ctypes.c_long
    return f, dll


def run_hand(f, t_end: float = 30.0, h: float = 5e-5, out_dt: float = 0.01, max_ev: int = 200000) -> dict:
    stride = int(round(out_dt / h))
    n_samples = int(np.ceil(t_end / h - 1e-9)) // stride + 1
    samples = np.empty((n_samples, 5, 4))
    ev_agent = np.empty(max_ev, np.int64)
    ev_step = np.empty(max_ev, np.int64)
    x_final = np.empty((5, 4))
    wall = ctypes.c_double()
    P_d, P_l = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_long)
    n = f(t_end, h, stride, samples.ctypes.data_as(P_d), n_samples, ev_agent.ctypes.data_as(P_l),
          ev_step.ctypes.data_as(P_l), max_ev, x_final.ctypes.data_as(P_d), ctypes.byref(wall))
    n = min(n, max_ev)
    return {"wall_s": wall.value, "events": [(int(a), int(s)) for a, s in zip(ev_agent[:n], ev_step[:n])],
            "x_final": x_final}


def measure(repeat: int = 5) -> dict:
    """elgen's Sim 2 against the hand-written program: wall times (min over ``repeat`` interleaved runs), their
    ratio, and whether the event logs (agent, step) and final states agree."""
    import elgen
    spec = elgen.load_spec(_paper_dir() / "sim2_directed.toml")
    build = elgen.codegen(spec)
    with tempfile.TemporaryDirectory(prefix="elgen-roofline-") as tmp:
        f, _dll = load_hand(Path(tmp))
        hand_walls, elgen_walls, scalar_walls, vector_walls = [], [], [], []
        res = hand = None
        for _ in range(repeat):
            hand = run_hand(f)
            hand_walls.append(hand["wall_s"])
            res = elgen.simulate(spec, build=build)
            elgen_walls.append(res.summary["wall_time_s"])
            scalar = elgen.simulate(spec, build=build, simd="off")
            scalar_walls.append(scalar.summary["wall_time_s"])
            vector = elgen.simulate(spec, build=build, math="vector")
            vector_walls.append(vector.summary["wall_time_s"])
    ev_elgen = [(int(a), int(s)) for a, s in zip(res.events_agent, res.events_step)]
    ev_hand = hand["events"]
    first_diff = next((k for k, (a, b) in enumerate(zip(ev_elgen, ev_hand)) if a != b), None)
    if first_diff is None and len(ev_elgen) != len(ev_hand):
        first_diff = min(len(ev_elgen), len(ev_hand))
    x_diff = float(np.max(np.abs(res.x_final[:, :4] - hand["x_final"])))
    e, hnd, sc = min(elgen_walls), min(hand_walls), min(scalar_walls)
    ex = res.summary["execution"]
    form = f"SIMD {ex['simd_isa']}, {ex['simd_lanes']} lanes" if ex["form"] == "simd" else f"{ex['form']} path"
    return {"elgen_s": e, "hand_s": hnd, "ratio": e / hnd, "elgen_runs_s": elgen_walls, "hand_runs_s": hand_walls,
            "scalar_s": sc, "scalar_ratio": sc / hnd, "scalar_runs_s": scalar_walls, "form": form,
            "scalar_same": bool(np.array_equal(scalar.x_final, res.x_final)),
            "vector_s": min(vector_walls), "vector_ratio": min(vector_walls) / hnd,
            "vector_events": len(vector.events_time) - 5, "vector_math": vector.summary["execution"]["math"],
            "events_elgen": len(ev_elgen) - 5, "events_hand": len(ev_hand) - 5, "same_events": first_diff is None,
            "first_differing_event": first_diff, "max_final_state_difference": x_diff,
            "fast_path": bool(res.summary.get("fast_path"))}
