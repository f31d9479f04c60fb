"""The MuJoCo line of ``make bench``: five UR5e arms (specs/examples/ur5e_constant_gain.toml) with MuJoCo as the
plant, elgen cosim's C loop (elgen/cosim/csrc/elgen_mjloop.c) and its Python loop against MuJoCo's own stepping
of the same model (the run folder's plant.xml loaded from its file, mj_step with τ held: mujoco_hold.c), all
timed in the same run (best of ``repeat``, interleaved)."""
from __future__ import annotations

import ctypes
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def measure(t_end: float = 3.0, repeat: int = 3) -> dict:
    import elgen
    from ..cosim.mujoco_loop import compile_against_mujoco
    from ..shipped import data_dir
    spec = elgen.load_spec(data_dir() / "examples" / "ur5e_constant_gain.toml")
    b = elgen.codegen(spec)
    hold = compile_against_mujoco((HERE / "mujoco_hold.c").read_text(), "elgen_mujoco_hold")
    f = hold.elgen_mujoco_hold
    P_d = ctypes.POINTER(ctypes.c_double)
    f.argtypes = [ctypes.c_char_p, ctypes.c_long, P_d, P_d, P_d, P_d, ctypes.c_char_p, ctypes.c_int]
    f.restype = ctypes.c_double
    c_walls, py_walls, ref_walls = [], [], []
    with tempfile.TemporaryDirectory(prefix="elgen-bench-mujoco-") as tmp:
        for k in range(repeat):
            rc = elgen.cosim(spec, t_end=t_end, build=b, loop="c")
            c_walls.append(rc.summary["wall_time_s"])
            if k == 0:
                folder = rc.save(Path(tmp) / "run", plots="none")
                xml = str(folder / "plant.xml").encode()
                steps = rc.summary["steps"]
                q0 = np.ascontiguousarray(rc.x[0, :, :spec.dof].reshape(-1))
                dq0 = np.ascontiguousarray(rc.x[0, :, spec.dof:2 * spec.dof].reshape(-1))
                tau0 = np.ascontiguousarray(rc.tau[0].reshape(-1))
            end, err = np.empty_like(q0), ctypes.create_string_buffer(512)
            s = f(xml, steps, q0.ctypes.data_as(P_d), dq0.ctypes.data_as(P_d), tau0.ctypes.data_as(P_d),
                  end.ctypes.data_as(P_d), err, 512)
            if s < 0:
                raise RuntimeError(f"MuJoCo cannot load {xml.decode()}: {err.value.decode()}")
            ref_walls.append(s)
            rp = elgen.cosim(spec, t_end=t_end, build=b, loop="python")
            py_walls.append(rp.summary["wall_time_s"])
    same = bool(np.array_equal(rc.x, rp.x) and np.array_equal(rc.events_time, rp.events_time)
                and np.array_equal(rc.events_agent, rp.events_agent))
    c, py, ref = min(c_walls), min(py_walls), min(ref_walls)
    return {"t_end": t_end, "steps": steps, "events": rc.summary["events"]["total"], "c_loop_s": c,
            "python_loop_s": py, "mujoco_own_s": ref, "c_over_mujoco": c / ref, "python_over_mujoco": py / ref,
            "c_per_step_us": c / steps * 1e6, "mujoco_per_step_us": ref / steps * 1e6,
            "c_runs_s": c_walls, "python_runs_s": py_walls, "mujoco_runs_s": ref_walls,
            "c_and_python_loops_identical": same, "loop": rc.summary["loop"]}


def line(r: dict) -> str:
    return (f"MuJoCo plant, five UR5e, {r['t_end']:g} s ({r['steps']} steps, {r['events']} events): elgen's C loop "
            f"{r['c_loop_s']:.3f} s ({r['c_per_step_us']:.1f} us/step), Python loop {r['python_loop_s']:.3f} s, "
            f"MuJoCo's own stepping of plant.xml with tau held {r['mujoco_own_s']:.3f} s "
            f"({r['mujoco_per_step_us']:.1f} us/step): C loop / MuJoCo = {r['c_over_mujoco']:.2f} (target <= 1.3), "
            f"Python loop / MuJoCo = {r['python_over_mujoco']:.2f}; C and Python loops bit-identical: "
            f"{r['c_and_python_loops_identical']}")


if __name__ == "__main__":
    print(line(measure()))
