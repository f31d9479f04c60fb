"""``elgen codegen SPEC [--out DIR]``: generate and compile the spec's agent library (cached by content hash)."""
from __future__ import annotations

from .common import add_spec_argument, load, print_json, say


def register(sub) -> None:
    p = sub.add_parser("codegen", help="C sources, header and shared library for one agent",
                       description="Generate C for one agent's closed loop and trigger (CasADi) and compile it with "
                                   "the elgen simulation driver into <DIR>/<name>-<hash>/ (DIR: --out, else "
                                   "$ELGEN_CODEGEN_DIR, else ./codegen_out). An unchanged structure reuses the build. "
                                   "Exit 2 on bad input, 3 when the compiler is missing or fails.")
    add_spec_argument(p)
    p.add_argument("--out", metavar="DIR", help="root folder of the builds (default ./codegen_out)")
    p.add_argument("--json", action="store_true", help="print the build description as JSON")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..codegen import codegen
    spec = load(args)
    b = codegen(spec, out=args.out, say=say)
    info = {"spec": spec.name, "folder": str(b.folder), "library": str(b.library), "header": str(b.folder / "elgen.h"),
            "hash": b.hash, "cached": b.cached, "build_time_s": b.build_time_s, "layout": b.layout}
    if args.json:
        print_json(info)
        return 0
    lay = b.layout
    print(f"spec {spec.name}: {lay['controller']} controller, {lay['trigger']} trigger, agent dof {lay['p']}")
    print(f"{'reused cached build' if b.cached else 'built'} in {b.build_time_s:.2f} s: {b.folder}")
    print(f"  library  {b.library.name}")
    print(f"  header   elgen.h (sizes, layouts, API); example: make -C {b.folder}")
    print(f"  state x  [{', '.join(lay['state'])}]")
    print(f"  memory m [{', '.join(lay['memory'])}]")
    print(f"  gains k  [{', '.join(lay['gains'][:12])}{', ...' if len(lay['gains']) > 12 else ''}]")
    return 0
