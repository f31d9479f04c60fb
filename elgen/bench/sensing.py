"""``python -m elgen.bench.sensing``: events and the consensus floor of the paper's Simulations 1-3 under each
trigger family with noisy and quantised sensing (issue 27's closing note; docs/simulation.md, "Real sensors").

For each spec and rule (trigger.kind = mixed, state, time): noise_q in {0, 1e-5, 1e-4, 1e-3} rad with noise_dq ten
times larger (measured at every rk4 step), and a 16-bit encoder (quantum_q = 2 pi / 2^16) with difference
velocities at 1 kHz. rk4 at the spec's step to --t-end (150 s). Prints a Markdown table; --json writes the rows.
--no-guards switches the Zeno guards off and sizes the event log for an event of every follower at every step,
so that runs whose rule fires densely under noise still reach --t-end (about 60 bytes per logged event).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

SIMS = ("sim1_undirected", "sim2_directed", "sim3_adaptive")
RULES = ("mixed", "state", "time")
NOISE = (0.0, 1e-5, 1e-4, 1e-3)
ENCODER = {"sensing.quantum_q": 2 * math.pi / 2 ** 16, "sensing.velocity": "difference", "sensing.period": 1e-3}


def cases():
    for s in NOISE:
        yield (f"noise {s:g}", {"sensing.noise_q": s, "sensing.noise_dq": 10 * s} if s else {})
    yield ("encoder 2pi/2^16, diff 1 kHz", ENCODER)


def main(argv=None) -> int:
    import elgen
    ap = argparse.ArgumentParser(prog="python -m elgen.bench.sensing", description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=150.0)
    ap.add_argument("--sims", default=",".join(SIMS))
    ap.add_argument("--rules", default=",".join(RULES))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", metavar="FILE")
    ap.add_argument("--no-guards", action="store_true")
    args = ap.parse_args(argv)
    root = Path(__file__).resolve().parents[2] / "specs" / "paper"
    rows = []
    print("| spec | rule | sensing | events | final max ‖q_i − q_0‖ | status | wall s |")
    print("|---|---|---|---:|---:|---|---:|")
    for name in args.sims.split(","):
        base = elgen.load_spec(root / f"{name}.toml")
        for rule in args.rules.split(","):
            for label, ov in cases():
                ov = dict(ov, **{"trigger.kind": rule, "simulation.t_end": args.t_end, "simulation.method": "rk4",
                                 "sensing.seed": args.seed})
                if args.no_guards:
                    steps = math.ceil(args.t_end / base.simulation.step)
                    ov.update({"simulation.zeno_events": 10 ** 12, "simulation.zeno_min_interval": 0.0,
                               "simulation.zeno_window": 0.0, "simulation.max_events": base.n * (steps + 2)})
                t0 = time.perf_counter()
                r = elgen.simulate(base.with_overrides(ov))
                s = r.summary
                row = {"spec": name, "rule": rule, "sensing": label, "events": s["events"]["total"],
                       "floor": s["final"]["max_position_error"], "status": s["status"], "t_final": s["t_final"],
                       "wall_s": time.perf_counter() - t0}
                rows.append(row)
                st = row["status"] if row["status"] == "ok" else f"{row['status']} at {row['t_final']:.4g} s"
                print(f"| {name} | {rule} | {label} | {row['events']} | {row['floor']:.3g} | {st} | "
                      f"{row['wall_s']:.1f} |", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
