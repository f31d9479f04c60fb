"""``elgen cosim SPEC --plant mujoco``: the spec's followers in another simulator under elgen's controller API."""
from __future__ import annotations

import math
from pathlib import Path

from .common import add_spec_argument, load, say


def register(sub) -> None:
    p = sub.add_parser("cosim", help="run the followers in MuJoCo, driven by the generated controller",
                       description="Co-simulation: the spec's URDF followers as MuJoCo models (RK4 at the spec's step "
                                   "h, gravity and armature as the spec says, no contacts or joint limits), each "
                                   "follower driven by elgen's per-agent controller API (elgen_controller.h) at every "
                                   "step, in a C loop against the MuJoCo library (--loop). Writes the same run folder as elgen simulate "
                                   "(summary.json with plant and loop fields, trajectory.npz, events.csv, plots) and "
                                   "the MuJoCo model as plant.xml; elgen verify reads it. Exit 2 on bad "
                                   "input (e.g. an agent without a URDF), 3 when the run diverges or triggers densely.")
    add_spec_argument(p)
    p.add_argument("--plant", choices=("mujoco",), default="mujoco", help="the simulator of the plant")
    p.add_argument("--out", metavar="DIR", help="run folder (default: codegen_out/runs/<spec name>-<plant>)")
    p.add_argument("--t-end", type=float, metavar="T", help="final time (default: the spec's)")
    p.add_argument("--regularize", type=float, default=None, metavar="I",
                   help="inertia (kg m^2) added to bodies MuJoCo would refuse (zero mass or inertia), "
                        "default 1e-9; its effect on M is reported")
    p.add_argument("--loop", choices=("auto", "c", "python"), default="auto",
                   help="who steps MuJoCo and the controllers: c (elgen's C loop against the mujoco package's "
                        "library, no Python between the steps), python, or auto (default: c when MuJoCo's headers "
                        "and library are found, else python with one line saying why)")
    p.add_argument("--codegen-dir", metavar="DIR", help="root folder of the builds")
    p.add_argument("--plots", choices=("auto", "overview", "all", "none"), default="auto",
                   help="figures: auto (by the network's size), overview, all, none (default auto)")
    p.add_argument("--no-plots", action="store_true", help="do not draw the PNG figures (= --plots none)")
    p.add_argument("--json", action="store_true", help="print summary.json instead of the tables")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..codegen import codegen, root_folder
    from ..cosim import cosim
    from ..cosim.mujoco_plant import DEFAULT_REGULARIZE
    from ..errors import SpecError
    from .simulate import exit_code, report
    spec = load(args)
    if args.t_end is not None and not (math.isfinite(args.t_end) and args.t_end > 0):
        raise SpecError(f"--t-end must be a positive number, got {args.t_end}", file="command line")
    reg = DEFAULT_REGULARIZE if args.regularize is None else args.regularize
    if not (math.isfinite(reg) and reg > 0):
        raise SpecError(f"--regularize must be a positive number, got {reg}", file="command line")
    from ..spec.urdf_agent import UrdfAgentSpec
    for g in spec.groups:
        if not isinstance(g.agent_spec, UrdfAgentSpec):
            raise SpecError("--plant mujoco runs agents given by a URDF; this spec's agent is written with "
                            "expressions (give [agent] urdf = \"...\", base, tip)", file=spec.path, key=g.key)
    b = codegen(spec, out=args.codegen_dir, say=say)
    res = cosim(spec, args.plant, t_end=args.t_end, build=b, regularize=reg, progress=True, loop=args.loop)
    folder = Path(args.out) if args.out else root_folder(args.codegen_dir) / "runs" / f"{spec.name}-{args.plant}"
    folder = res.save(folder, plots="none" if args.no_plots else args.plots)
    report(res.summary, args.json)
    reg_info = res.summary["inertia_regularization"]
    if reg_info["bodies"] and not args.json:
        md = reg_info["M_difference"]
        print(f"MuJoCo inertia regularisation: {len(reg_info['bodies'])} bodies got {reg:g} kg m^2; "
              f"max |M_mujoco - M_elgen| = {md['max_abs']:.3g} ({md['max_rel']:.3g} of max |M|)")
    print(f"results in {folder}")
    return exit_code(res.summary, folder, "cosim")
