"""C generation for one agent: the AgentLaw's functions and the model functions, by CasADi's CodeGenerator."""
from __future__ import annotations

import re

import casadi as ca

from ..control import AgentLaw
from .compiler import CASADI_TYPES

AGENT_SOURCE = "elgen_agent"       # elgen_agent.c / elgen_agent.h: the functions the driver and controller API call
MODEL_SOURCE = "elgen_model"       # elgen_model.c / elgen_model.h: every other generated function
# The hot functions go into the driver's translation unit (inlined, -O3); the rest (the model M, C, g, Y,
# θ, q̈, the trigger errors and Lyapunov terms: most of the code of a big robot, called from Python or a
# user's C) into a second unit compiled at the same time with flags chosen by its size (compiler.py).
HOT_FUNCTIONS = ("elgen_rhs", "elgen_hold", "elgen_trigger", "elgen_ctrl_rate")


def model_functions(agent) -> list[ca.Function]:
    """The agent model as C-callable functions (eq. el_dynamics_1, property P6)."""
    q, dq, x, y, par = agent.q_sx, agent.dq_sx, agent.x_sx, agent.y_sx, agent.p_sx
    tau, qddot = agent.tau_sx, agent.qddot_sx          # eq. el_dynamics_1 solved for q̈
    return [
        ca.Function("elgen_M", [q, par], [agent.M_sx], ["q", "par"], ["M"]),
        ca.Function("elgen_C", [q, dq, par], [agent.C_sx], ["q", "dq", "par"], ["C"]),
        ca.Function("elgen_g", [q, par], [agent.g_sx], ["q", "par"], ["g"]),
        ca.Function("elgen_Y", [q, dq, x, y], [agent.Y_sx], ["q", "dq", "x", "y"], ["Y"]),
        ca.Function("elgen_theta", [par], [agent.theta_sx], ["par"], ["theta"]),
        ca.Function("elgen_qddot", [q, dq, tau, par], [qddot], ["q", "dq", "tau", "par"], ["qddot"]),
    ]


def rhs_uses_sums(law: AgentLaw) -> bool:
    """Whether the closed loop ẋ_i reads s_q,i or s_v,i (the constant-gain loop does not: only its trigger
    and its sampled input do), so the driver forms the neighbour sums at every stage only when needed."""
    ins = law.rhs.sx_in()
    names = law.rhs.name_in()
    sums = ca.vertcat(ins[names.index("sq")], ins[names.index("sv")])
    return bool(ca.depends_on(law.rhs.call(ins)[0], sums))


def controller_rate_function(law: AgentLaw) -> ca.Function:
    """elgen_ctrl_rate(x, sq, sv, tau, par, k) -> xc_dot: the controller states' part of the closed loop
    (μ̇_i of eq. control_gain, Θ̂̇_i of eq. r17), for the per-agent controller API (elgen_controller.h)."""
    ins = [ca.SX.sym(nm, law.rhs.size1_in(i)) for i, nm in enumerate(law.rhs.name_in())]
    xdot = law.rhs(*ins)
    return ca.Function("elgen_ctrl_rate", ins, [xdot[2 * law.p:]], law.rhs.name_in(), ["xc_dot"])


def controller_functions(law: AgentLaw) -> list[ca.Function]:
    """The functions the controller API calls (their work sizes size the controller struct)."""
    return [law.trigger, law.hold, controller_rate_function(law)]


def work_sizes(functions: list[ca.Function]) -> dict:
    """Largest CasADi work sizes over ``functions`` (the arrays elgen_controller holds)."""
    return {"arg": max(f.sz_arg() for f in functions), "res": max(f.sz_res() for f in functions),
            "iw": max(f.sz_iw() for f in functions), "w": max(f.sz_w() for f in functions)}


def all_functions(law: AgentLaw, agent) -> list[ca.Function]:
    return law.functions() + [controller_rate_function(law)] + model_functions(agent)


def renamed(f: ca.Function, name: str) -> ca.Function:
    """``f`` under another C name (the same expression graph, so the same arithmetic)."""
    ins = f.sx_in()
    return ca.Function(name, ins, f.call(ins), f.name_in(), f.name_out())


def structure_prefix(s: int) -> str:
    """C prefix of structure s's functions in a mixed build (elgen_s0_rhs, ...)."""
    return f"elgen_s{s}_"


def fleet_functions(laws, agents) -> list[ca.Function]:
    """Every structure's functions: under their own names (elgen_rhs, ...) for one structure, renamed
    elgen_s<k>_rhs, ... for the structures of a mixed build."""
    if len(laws) == 1:
        return all_functions(laws[0], agents[0])
    out = []
    for k, (law, agent) in enumerate(zip(laws, agents)):
        out += [renamed(f, structure_prefix(k) + f.name()[len("elgen_"):]) for f in all_functions(law, agent)]
    return out


def code_generator(source: str = AGENT_SOURCE) -> ca.CodeGenerator:
    prefix = "elgen_cg_" if source == AGENT_SOURCE else "elgen_cgm_"    # file-local helpers of the two units
    return ca.CodeGenerator(source + ".c", {
        "casadi_int": CASADI_TYPES["casadi_int"], "casadi_real": CASADI_TYPES["casadi_real"],
        "with_header": True, "prefix": prefix, "with_export": True})


def _parts(law: AgentLaw, agent) -> dict[str, list[ca.Function]]:
    fs = all_functions(law, agent)
    return {AGENT_SOURCE: [f for f in fs if f.name() in HOT_FUNCTIONS],
            MODEL_SOURCE: [f for f in fs if f.name() not in HOT_FUNCTIONS]}


def generate_source(law: AgentLaw, agent) -> str:
    """The C text of the agent functions, both units (deterministic: it is hashed)."""
    out = []
    for source, functions in _parts(law, agent).items():
        cg = code_generator(source)
        for f in functions:
            cg.add(f)
        out.append(cg.dump())
    return "\n".join(out)


def _is_hot(name: str) -> bool:
    """rhs, hold, trigger and ctrl_rate of any structure (elgen_rhs, elgen_s1_rhs, ...)."""
    return any(name == h or (name.startswith("elgen_s") and name.endswith(h[len("elgen"):])) for h in HOT_FUNCTIONS)


FAST_FUNCTIONS = ("elgen_rhs", "elgen_hold", "elgen_trigger")    # what the driver calls on its fast path


def fast_functions(law: AgentLaw, zero: set[int], prefix: str = "elgen_") -> tuple[list[ca.Function], dict]:
    """The driver's fast path (elgen/codegen/specialize.py): <prefix>rhs_fast, <prefix>hold_fast,
    <prefix>trigger_fast with the parameter entries ``zero`` built in as 0 and the parameter arithmetic taken
    out into <prefix><name>_fast_pc(par, k) -> pc, the time-only values into <prefix><name>_fast_tt(t, pc)
    -> tt; and what build.json records of them. ``prefix``: "elgen_", or structure_prefix(k) of a mixed build."""
    from .specialize import specialize
    out, info = [], {}
    for f in (law.rhs, law.hold, law.trigger):
        sp = specialize(f, zero, prefix + f.name()[len("elgen_"):] + "_fast")
        out += [sp.fast, sp.pc] + ([sp.tt] if sp.tt is not None else [])
        info[f.name()] = {"instructions": sp.n_general, "fast_instructions": sp.n_fast, "hoisted": sp.npc,
                          "hoisted_instructions": sp.pc.n_instructions()}
        if sp.tt is not None:
            info[f.name()].update(time_shared=sp.ntt, time_instructions=sp.tt.n_instructions())
    return out, info


def _sizes(fast: list[ca.Function], prefix: str, what: str) -> dict[str, int]:
    """{"rhs": size of input ``what`` of <prefix>rhs_fast, ...} over the fast functions that have it."""
    return {f.name()[len(prefix):-len("_fast")]: f.size1_in(f.name_in().index(what))
            for f in fast if f.name().startswith(prefix) and f.name().endswith("_fast") and what in f.name_in()}


def fast_block(zeros: list[set[int]], npars: list[int], fast: list[ca.Function], prefixes: list[str]) -> str:
    """C appended to elgen_agent.c with the fast functions of each structure (one, or those of a mixed
    build): their sizes, which entries of par they take as 0 (the driver takes the fast path when those are
    +0.0 for every follower of the structure), and the table elgen_fast_table[structure]."""
    ntt = [_sizes(fast, pre, "tt") for pre in prefixes]
    npc = [_sizes(fast, pre, "pc") for pre in prefixes]
    lines = ["", "/* The fast path (elgen/codegen/specialize.py): <prefix>rhs_fast, <prefix>hold_fast and <prefix>trigger_fast",
             "   compute what the general rhs, hold and trigger compute, bit for bit, with the par entries marked",
             "   here fixed to 0 and their parameter arithmetic done once per follower by <prefix><name>_fast_pc(par) -> pc,",
             "   their time-only values by <prefix><name>_fast_tt(t, pc) -> tt. The driver calls them when those",
             "   entries are +0.0 for every follower (of the structure), else the general ones. */",
             "#define ELGEN_FAST_PATH 1",
             f"#define ELGEN_FAST_SZ_ARG {max(f.sz_arg() for f in fast)}",
             f"#define ELGEN_FAST_SZ_RES {max(f.sz_res() for f in fast)}",
             f"#define ELGEN_FAST_NTT_RHS {max(t['rhs'] for t in ntt)}",
             f"#define ELGEN_FAST_NTT_TRIGGER {max(t['trigger'] for t in ntt)}"]
    if len(prefixes) == 1:                       # one structure: compile-time strides
        lines += [f"#define ELGEN_FAST_NPC_{k} {max(v, 1)}" for k, v in sorted(npc[0].items())]
        lines += [f"#define ELGEN_FAST_NTT_{k} {v}" for k, v in sorted(ntt[0].items())]
    lines += ["typedef int (*elgen_fast_fn)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int);",
              "typedef int (*elgen_fast_work_fn)(casadi_int*, casadi_int*, casadi_int*, casadi_int*);",
              "typedef struct {",
              "  elgen_fast_fn rhs, hold, trigger, rhs_pc, hold_pc, trigger_pc, rhs_tt, trigger_tt;",
              "  elgen_fast_work_fn work[8];      /* of the eight, in this order */",
              "  casadi_int npc_rhs, npc_hold, npc_trigger, ntt_rhs, ntt_trigger, npar;",
              "  const unsigned char* zero;       /* (npar) 1: built in as 0 */",
              "} elgen_fast_structure;"]
    rows = []
    for k, (pre, zero, npar) in enumerate(zip(prefixes, zeros, npars)):
        mask = ", ".join("1" if j in zero else "0" for j in range(npar)) or "0"
        lines.append(f"static const unsigned char elgen_fast_zero_{k}[{max(npar, 1)}] = {{{mask}}};")
        fns = [f"{pre}{n}_fast{suf}" for suf in ("", "_pc", "_tt") for n in ("rhs", "hold", "trigger")
               if not (suf == "_tt" and n == "hold")]
        rows.append("  {" + ", ".join(fns) + ",\n   {" + ", ".join(f + "_work" for f in fns) + "},\n   "
                    + ", ".join(str(max(v, 1)) for v in (npc[k]["rhs"], npc[k]["hold"], npc[k]["trigger"]))
                    + f", {ntt[k]['rhs']}, {ntt[k]['trigger']}, {npar}, elgen_fast_zero_{k}}}")
    lines += [f"static const elgen_fast_structure elgen_fast_table[{len(prefixes)}] = {{", ",\n".join(rows), "};"]
    if len(prefixes) > 1:                        # direct calls by structure, so that the compiler can inline them
        cases = " ".join(f"case {k}: {pre}##name##_fast(a, r, iw, w, 0); break;" for k, pre in enumerate(prefixes))
        lines.append(f"#define ELGEN_FAST_DISPATCH(s, name, a, r, iw, w) switch (s) {{ {cases} default: break; }}")
    lines.append("")
    return "\n".join(lines)


def write_sources(laws, agents, folder: str, fast: list[ca.Function] | None = None, fast_c: str = "") -> None:
    """Write elgen_agent.c/.h (hot) and elgen_model.c/.h (the rest) into ``folder``: one AgentLaw and model,
    or one per structure of a mixed build (lists). ``fast``: the specialised hot functions of a one-structure
    build (fast_functions), added to elgen_agent.c with ``fast_c`` (fast_block) after them."""
    if isinstance(laws, AgentLaw):
        laws, agents = [laws], [agents]
    fs = fleet_functions(laws, agents)
    for source, functions in ((AGENT_SOURCE, [f for f in fs if _is_hot(f.name())] + list(fast or [])),
                              (MODEL_SOURCE, [f for f in fs if not _is_hot(f.name())])):
        cg = code_generator(source)
        for f in functions:
            cg.add(f)
        cg.generate(folder.rstrip("/") + "/")
    if fast:
        path = f"{folder.rstrip('/')}/{AGENT_SOURCE}.c"
        with open(path) as fh:
            text = fh.read()
        with open(path, "w") as fh:
            fh.write(_without_null_checks(text, [f.name() for f in fast if f.name().endswith("_fast")]) + fast_c)


_ARG = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")
_RES = re.compile(r"if \(res\[(\d+)\]!=0\) ")


def _without_null_checks(text: str, names: list[str]) -> str:
    """The bodies of the fast functions ``names`` without CasADi's checks for absent (NULL) arguments and
    results: the driver always passes every one, and the checks cost a branch per entry."""
    out, pos = [], 0
    for name in names:
        start = text.find(f"/* {name}:(", pos)
        end = text.find("\n}\n", start)
        if start < 0 or end < 0:
            raise RuntimeError(f"generated code: the body of {name} not found")
        body = _RES.sub("", _ARG.sub(r"arg[\1][\2]", text[start:end]))
        out += [text[pos:start], body]
        pos = end
    return "".join(out) + text[pos:]


STRUCTURE_FIELDS = ("rhs", "hold", "trigger", "ctrl_rate")
STRUCTURE_WORK = ("rhs", "hold", "trigger", "ctrl_rate")


def structures_header(laws, agents) -> str:
    """elgen_structures.h of a mixed build: the table the driver dispatches through (elgen_api.h)."""
    rows = []
    for k, (law, agent) in enumerate(zip(laws, agents)):
        pre = structure_prefix(k)
        fns = ", ".join(pre + f for f in STRUCTURE_FIELDS)
        work = ", ".join(f"{pre}{f}_work" for f in STRUCTURE_WORK)
        rows.append(f'  {{"{agent.name}", {law.nx}, {law.npar}, {law.nk}, {fns}, {work}}}')
    return ("/* The agent structures of this mixed build (generated by elgen): follower i of a problem uses\n"
            " * elgen_structure_table[problem.structure[i]]. Included by elgen.h. */\n"
            "#ifndef ELGEN_STRUCTURES_H\n#define ELGEN_STRUCTURES_H\n"
            f"static const elgen_structure elgen_structure_table[ELGEN_NSTRUCT] = {{\n" + ",\n".join(rows)
            + "\n};\n#endif\n")
