"""``elgen simulate SPEC``: run the compiled event-triggered simulator and save the run folder."""
from __future__ import annotations

import math
import sys
from pathlib import Path

from .common import add_spec_argument, load, print_json, print_table, say

FAILED = ("diverged", "zeno_suspected", "step_limit", "event_limit")


def register(sub) -> None:
    p = sub.add_parser("simulate", help="run the compiled event-triggered simulation",
                       description="Simulate the spec with the compiled C driver (building the library first if "
                                   "needed) and write summary.json, trajectory.npz, events.csv and plots to the run "
                                   "folder (--out, default <codegen root>/runs/<name>). Exit 3 when the run ends "
                                   "diverged, zeno_suspected or at a step/event limit (partial results are saved).")
    add_spec_argument(p)
    p.add_argument("--out", metavar="DIR", help="run folder (default: codegen_out/runs/<spec name>)")
    p.add_argument("--method", choices=("rk4", "dopri5"), help="integration method (default: the spec's)")
    p.add_argument("--t-end", type=float, metavar="T", help="final time (default: the spec's)")
    p.add_argument("--codegen-dir", metavar="DIR", help="root folder of the builds (default $ELGEN_CODEGEN_DIR "
                                                        "or ./codegen_out)")
    p.add_argument("--plots", choices=("auto", "overview", "all", "none"), default="auto",
                   help="which PNG figures: auto or overview (default: overview.png, the paper's figure layout "
                        "for up to 6 followers with up to 3 coordinates, else the network-level picture), all "
                        "(also coordinates, velocities, mu, theta_hat and events as figures of their own), none")
    p.add_argument("--no-plots", action="store_true", help="do not draw the PNG figures (= --plots none)")
    p.add_argument("--json", action="store_true", help="print summary.json instead of the tables")
    p.add_argument("--simd", choices=("auto", "avx512", "avx2", "off"), default=None,
                   help="the SIMD form of the fast path: auto (default, or $ELGEN_SIMD): the widest instruction set "
                        "the CPU runs, W followers at once; avx2: at most AVX2 (4 lanes); off: one follower at a time. "
                        "The run is the same bit for bit")
    p.add_argument("--threads", metavar="N", default=None,
                   help="split the followers over N threads within each step (a number, or auto: the CPUs this "
                        "process may use; default 1, or $ELGEN_THREADS); only above the size where it pays, "
                        "the same run bit for bit")
    p.add_argument("--math", choices=("libm", "vector"), default=None,
                   help="libm (default, or $ELGEN_MATH): every function as the scalar code computes it (bit-identical "
                        "runs); vector: the SIMD form takes elgen's vector sin and cos (error below one ulp): faster, "
                        "but the run differs from the scalar path by rounding")
    p.set_defaults(run=run)


def _fmt(v, digits=6):
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{digits}g}" if math.isfinite(v) else str(v)
    return str(v)


def report(s: dict, as_json: bool = False) -> None:
    """The run's table and summary lines on stdout (or summary.json with ``as_json``)."""
    if as_json:
        print_json(s)
        return
    ev = s["events"]
    plant = (f" ({s['plant']} plant" + (f", {'C' if s['loop'] == 'c' else 'Python'} loop" if s.get("loop") else "")
             + ")") if s.get("plant") else ""
    print(f"spec {s['spec']}: {s['controller']} / {s['trigger']} trigger, {s['method']}"
          + (f" h = {s['step']:g}" if s["step"] else f" rtol {s['rtol']:g}, atol {s['atol']:g}")
          + f", t_end {s['t_end']:g} s, {s['n_agents']} followers{plant}")
    rows = [(i + 1, ev["per_agent"][i], _fmt(ev["min_inter_event_time"][i]), _fmt(ev["t_delta"][i]))
            for i in range(min(s["n_agents"], 30))]
    print_table(rows, ["agent", "events (t>0)", "min inter-event time", "t_delta"])
    if s["n_agents"] > 30:
        print(f"({s['n_agents'] - 30} more agents in summary.json)")
    print(f"events total {ev['total']}; steps {s['steps']}; simulation {s['wall_time_s']:.3f} s, "
          f"build {s['build_time_s']:.2f} s ({'cached' if s['build']['cached'] else 'compiled'})")
    print(f"final: max ||q_i - q_0|| = {_fmt(s['final']['max_position_error'])}, "
          f"max ||dq_i|| = {_fmt(s['final']['max_velocity'])} at t = {_fmt(s['t_final'])}; "
          f"converged (< {s['consensus_tol']:g}): {'yes' if s['converged'] else 'no'}")
    print(f"status: {s['status']}" + (f" ({s['message']})" if s["message"] else ""))
    se = s.get("sensing")
    if se:
        print(f"sensing: noise q {se['noise_q']}, dq {se['noise_dq']}; quantum q {se['quantum_q']}, dq "
              f"{se['quantum_dq']}; velocity {se['velocity']}; period {se['period']:g} s; seed {se['seed']} "
              "(the controllers see the measurement, the plant the true state)")
    ex = s.get("execution")
    if ex:
        form = {"simd": f"the SIMD form ({ex['simd_isa']}, {ex['simd_lanes']} lanes)", "fast": "the scalar fast path",
                "general": "the general functions"}[ex["form"]]
        math = ", elgen's vector sin and cos (not bit-identical to the scalar path)" if ex.get("math") == "vector" else ""
        print(f"executed with {form}{math} on {ex['threads']} thread{'s' if ex['threads'] != 1 else ''}")


def exit_code(s: dict, folder, command: str = "simulate") -> int:
    if s["status"] in FAILED:
        print(f"elgen {command}: run ended with status {s['status']}: {s['message']} (partial results saved in "
              f"{folder})", file=sys.stderr)
        return 3
    if s["status"] == "interrupted":
        return 130
    return 0


def run(args) -> int:
    plots = "none" if args.no_plots else args.plots
    from .plot_worker import PlotWorker
    worker = PlotWorker.start() if plots != "none" else None    # imports matplotlib while this one runs
    try:
        from ..codegen import codegen, root_folder
        from ..errors import SpecError
        from ..sim import simulate
        from ..sim.execution import Execution
        how = Execution.resolve(args.simd, args.threads, args.math)   # bad values: exit 2 before building
        spec = load(args)
        if args.t_end is not None and not (math.isfinite(args.t_end) and args.t_end > 0):
            raise SpecError(f"--t-end must be a positive number, got {args.t_end}", file="command line")
        b = codegen(spec, out=args.codegen_dir, say=say, with_law=False)
        res = simulate(spec, method=args.method, t_end=args.t_end, build=b, progress=True, simd=how.simd_name,
                       threads=how.threads, math=how.math)
        folder = Path(args.out) if args.out else root_folder(args.codegen_dir) / "runs" / spec.name
        report(res.summary, args.json)        # the run's own report first; the figures take longer
        sys.stdout.flush()
        folder = res.save(folder, plots=plots, plot_worker=worker)
        worker = None
    finally:
        if worker is not None:
            worker.cancel()
    print(f"results in {folder}")
    return exit_code(res.summary, folder)
