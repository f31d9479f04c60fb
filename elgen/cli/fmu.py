"""``elgen fmu SPEC --kind controller|network [--interface cs|me] [--fmi-version 2|3]``: an FMU of the spec."""
from __future__ import annotations

from .common import add_spec_argument, load, print_json, say


def register(sub) -> None:
    p = sub.add_parser("fmu", help="FMU (FMI 2.0 or 3.0) of one follower's controller or of the closed loop",
                       description="Write an FMU (modelDescription.xml, sources/ that build it alone, "
                                   "binaries/<platform>/*.so, documentation/). --kind controller: follower --agent's "
                                   "event-triggered controller (inputs q, dq, sq, sv; outputs tau, event, events; the "
                                   "spec's gains and model parameters as FMI parameters). --kind network: the whole "
                                   "closed loop (outputs q, dq, tau, events per follower), stepped by elgen's rk4 "
                                   "driver at the spec's h (--interface cs, the default) or integrated by the master "
                                   "with the triggers as event indicators (--interface me, FMI 2.0 Model Exchange). "
                                   "--fmi-version 3: FMI 3.0 Co-Simulation with array variables. Every FMU can save, "
                                   "restore and serialise its state and refuses parameters outside their valid set. "
                                   "Default output: <build folder>/fmu/. Exit 2 on bad input, 3 when the compiler "
                                   "fails.")
    add_spec_argument(p)
    p.add_argument("--kind", choices=("controller", "network"), default="controller",
                   help="what the FMU holds (default: controller)")
    p.add_argument("--interface", choices=("cs", "me"), default="cs",
                   help="cs: Co-Simulation (default); me: Model Exchange (--kind network, FMI 2.0)")
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2, dest="fmi_version",
                   help="FMI version (default 2; 3: Co-Simulation)")
    p.add_argument("--agent", type=int, default=1, metavar="I", help="the follower of a controller FMU (1-based, "
                                                                   "default 1)")
    p.add_argument("--out", metavar="FILE.fmu", help="the FMU file (default: inside the build folder)")
    p.add_argument("--codegen-dir", metavar="DIR", help="root folder of the builds")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..errors import SpecError
    from ..fmu import export_fmu
    spec = load(args)
    if args.out is not None and not args.out.endswith(".fmu"):
        raise SpecError(f"--out must name a .fmu file, got {args.out!r}", file="command line")
    f = export_fmu(spec, args.kind, agent=args.agent, out=args.out, interface=args.interface,
                   fmi_version=args.fmi_version, codegen_dir=args.codegen_dir, say=say)
    info = {"fmu": str(f.path), "kind": f.kind, "interface": f.interface, "fmi_version": f.fmi_version,
            "model_identifier": f.model_identifier, "guid": f.guid, "agent": f.agent, "variables": f.n_variables}
    if args.json:
        print_json(info)
    else:
        who = f" of follower {f.agent}" if f.agent else ""
        what = "model exchange" if f.interface == "me" else "co-simulation"
        print(f"spec {spec.name}: {f.kind} FMU{who} (FMI {f.fmi_version}.0 {what}, {f.n_variables} variables)")
        print(f"  {f.path}")
        print(f"  model identifier {f.model_identifier}, GUID {f.guid}")
    return 0
