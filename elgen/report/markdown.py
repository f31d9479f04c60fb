"""The Markdown writer: one function per section of report.md, each reading only the report's data (the
same numbers as report.json) and its Table objects. ``SECTIONS`` is the order; a new section (e.g. the
verification summary) is one more function in that tuple."""
from __future__ import annotations

import math

from .published import TRIGGER_NAMES, TRIGGERS
from .verification import failing_claims


def fmt(v, kind: str = "num") -> str:
    if v is None:
        return "–"
    if isinstance(v, str):
        return v
    if isinstance(v, bool):
        return "yes" if v else "no"
    if kind == "int":
        return str(int(v))
    x = float(v)
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    if math.isnan(x):
        return "undefined"
    return f"{x:.4g}" if kind == "time" else f"{x:.5g}"


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def table_md(t) -> str:
    lines = [f"**{t.title}**", "", "| " + " | ".join(_cell(h) for h in t.headers) + " |",
             "|" + "|".join("---" for _ in t.headers) + "|"]
    for r, row in enumerate(t.rows):
        kinds = t.formats if r not in t.row_formats else t.formats[:1] + [t.row_formats[r]] * (len(row) - 1)
        lines.append("| " + " | ".join(_cell(fmt(v, k)) for v, k in zip(row, kinds)) + " |")
    if t.note:
        lines += ["", t.note]
    return "\n".join(lines) + "\n"


def _figure(path: str, caption: str) -> str:
    return f"![{caption}]({path})\n\n*{caption}*\n"


# -- sections -----------------------------------------------------------------------------------------
def header(data, tables) -> str:
    h = data["horizons"]
    mode = (f"**quick build** (`--quick`: {h['section_3b']:g} s horizons, long runs {h['long']:g} s) — not the "
            "paper's horizons" if data["quick"] else "full build")
    lines = ["# elgen: reproducing *Event-triggered leader-follower consensus of networked Euler-Lagrange agents*",
             "", f"Built by `{data['command']}` with elgen {data['elgen_version']} on {data['created']}; {mode}; "
             f"{data['timings']['total_s']:.0f} s. Every number below is in `report.json`; every run's folder "
             "(summary.json, trajectory.npz, events.csv, spec.json) is under `runs/`. Equation and table names are "
             "the paper's `\\label{}`s. The paper's published numbers are read from "
             f"`{data['published_file']}`.", ""]
    if data["failures"]:
        lines += ["## Failed runs", "", "These runs raised an error; the sections that need them show `–`.", ""]
        lines += [f"- `{f['key']}`: {f['error']}" for f in data["failures"]] + [""]
    return "\n".join(lines)


def section_3b(data, tables) -> str:
    s3 = data["section_3b"]
    pub = data["published"]
    lines = ["## 1. Section III-B: state, time and mixed trigger functions (one-link arms)", "",
             f"Controller eq. control_input_1 with the SDTF (eq. state_trigger_function), TDTF "
             f"(eq. time_trigger_function) and MTF (eq. mixed_trigger_function); rk4 with the paper's step "
             f"h = {pub['step']:g} s, {data['horizons']['section_3b']:g} s (the paper: {pub['t_end']:g} s). "
             f"Specs: `specs/paper/one_link_{{state,time,mixed}}.toml`.", ""]
    if s3.get("chosen"):
        lines += [f"> {s3['chosen']}", ""]
    for key in ("table_events", "table_min_inter_event_time", "table_t_delta"):
        lines += [table_md(tables[key]), ""]
    cons = []
    for trig in TRIGGERS:
        c = s3["consensus"].get(f"{trig}_rk4")
        if c:
            cons.append(f"{TRIGGER_NAMES[trig]} " + (f"from t = {c['time']:.4g} s" if c["time"] is not None
                                                     else f"not within {c['t_final']:g} s (max‖q_i − q_0‖ = "
                                                          f"{c['final_position_error']:.2g} at the end)"))
    if cons:
        tol = next(iter(s3["consensus"].values()))["tol"]
        lines += [f"Consensus (max‖q_i − q_0‖ and max‖q̇_i‖ below {tol:g} to the end of the run): "
                  + "; ".join(cons) + ".", ""]
    lines += ["Δ_i is Definition def:min_IE_time (t = 0 counts as the first event); t_Δi is the first event time "
              "opening an interval of length Δ_i (Definition def:inf_time_delta as DESIGN.md §2 reads it).", ""]
    for trig in TRIGGERS:
        fig = s3["figures"].get(f"{trig}_rk4")
        if fig:
            lines.append(_figure(fig, f"{TRIGGER_NAMES[trig]} with rk4: coordinates, comparison term, event times "
                                      f"(Fig. {trig}_trigger_function)"))
    d = s3.get("dense_triggering")
    if d:
        lines += ["**Dense triggering of the SDTF at velocity zero-crossings (rk4)**", "",
                  "A burst is a run of events at consecutive rk4 steps (inter-event time h). Zero-crossings of v_i "
                  f"are found on the {d['output_step']:g} s samples.", "",
                  "| agent | zero-crossings of v_i | bursts | events in bursts | bursts' largest distance to a "
                  "crossing (s) | crossings with a burst |", "|---|---|---|---|---|---|"]
        for a in d["agents"]:
            lines.append(f"| {a['agent']} | {len(a['zero_crossings'])} | {len(a['bursts'])} | {a['burst_events']} | "
                         f"{fmt(a['max_distance_to_crossing'], 'time')} | {a['crossings_with_burst']} |")
        lines.append("")
    return "\n".join(lines)


def section_dopri5(data, tables) -> str:
    s3 = data["section_3b"]
    lines = ["## 2. The same comparison with dopri5 (event times not quantised to the step)", "",
             "Dormand–Prince 5(4), trigger roots located on the dense output (docs/simulation.md); the specs' "
             "tolerances.", ""]
    for key in ("methods_events", "methods_min_inter_event_time", "methods_t_delta"):
        lines += [table_md(tables[key]), ""]
    z = s3.get("zeno")
    if z:
        lines += [f"**Finding.** With dopri5 the SDTF run stops `zeno_suspected` at t = {z['time']:.6g} s: "
                  f"{z['message']}. Agent {z['agent']} had {z['events_in_last_window']} events in the last "
                  f"{z['window'] * 1e3:g} ms, its velocity there is {z['velocity_at_stop']:.2g}"
                  + (f", and the rk4 run's v_{z['agent']} crosses zero at t = {z['reference_crossing']:.6g} s "
                     f"(rk4 t_Δ{z['agent']} = {fmt(z['reference_t_delta'], 'time')} s)"
                     if z.get("reference_crossing") is not None else "")
                  + ". The rk4 minimum inter-event time h is the step size bounding this accumulation of events. "
                  "The dopri5 SDTF counts above cover only the time before the stop.", ""]
    elif s3["dopri5"].get("state"):
        lines += [f"**Finding.** The dopri5 SDTF run ended with status `{s3['dopri5']['state']['status']}`: no "
                  "Zeno stop.", ""]
    for trig in TRIGGERS:
        fig = s3["figures"].get(f"{trig}_dopri5")
        if fig:
            lines.append(_figure(fig, f"{TRIGGER_NAMES[trig]} with dopri5"))
    return "\n".join(lines)


def section_sensitivity(data, tables) -> str:
    if "sensitivity" not in tables:
        return ""
    rows = data["sensitivity"]["rows"]
    lines = ["## 3. How much Tables II-IV depend on what the paper does not state", "",
             "The Section III-B runs (rk4, paper's step) repeated with other plausible values of the CHOSEN "
             "parameters (inertia = m l² + J of Kelly eq. 3.5; the paper states none of them):", ""]
    lines += [f"- `{r['variation']}`: {r['description']}" for r in rows] + ["", table_md(tables["sensitivity"]), ""]
    return "\n".join(lines)


def section_simulations(data, tables) -> str:
    lines = ["## 4. Simulations 1-3 (Section VI)", "",
             "Two-link arms, Table I's initial states; the figures show the horizon of the paper's figures, the "
             "long run gives the time from which max‖q_i − q_0‖ and max‖q̇_i‖ stay below the tolerance.", "",
             table_md(tables["simulations"]), ""]
    captions = {"sim1": "Simulation 1 (Fig. controller_1): coordinates, velocities, μ_i, event times",
                "sim2": "Simulation 2 (Fig. controller_2): coordinates, velocities, event times",
                "sim3": "Simulation 3 (Fig. controller_3): coordinates, velocities, event times"}
    for name, d in data["simulations"].items():
        if d.get("chosen"):
            lines += [f"{name} (`{d['spec']}`): {d['chosen']}", ""]
        if d.get("figure"):
            lines.append(_figure(d["figure"], captions.get(name, name)))
    return "\n".join(lines)


def section_gains(data, tables) -> str:
    g = data.get("gain_design")
    lines = ["## 5. Gain design for Simulation 2 (Theorem theorem:directed_main_MI, repaired Appendix B)", ""]
    if not g or "error" in g:
        return "\n".join(lines + [f"The gain design failed: {g['error'] if g else 'not run'}", ""])
    p = g["published"]
    verdict = "lie in" if g["certified_at_published"] else "do **not** lie in"
    lines += [f"`elgen design` (docs/gain-design.md) with the paper's μ = {p['mu']:g}, β1 = {p['beta1']:g}, "
              f"β2 = {p['beta2']:g}: they {verdict} the certified set.", "", table_md(tables["gain_design"]), ""]
    if g["failing_at_published"]:
        lines += ["Conditions failing at the paper's gains: " + "; ".join(g["failing_at_published"]) + ".", ""]
    lines += [f"- {n}" for n in g["notes"]] + [""]
    return "\n".join(lines)


def section_verification(data, tables) -> str:
    ver = data.get("verification")
    if not ver:
        return ""
    lines = ["## 6. Verification: the proofs' claims on these runs (elgen verify)", "",
             "`elgen.verify` (docs/verification.md) on each run: every claim of the controller's stability proof "
             "evaluated along the trajectory and, by a multi-start search for counterexamples, in state space. "
             "The margin is the worst relative margin (negative: violated); informational rows are forms as "
             "printed in the paper, reported but not required.", ""]
    for key, rep in ver.items():
        if "error" in rep:
            lines += [f"**{key}**: verify failed: {rep['error']}", ""]
            continue
        bad = failing_claims(rep)
        verdict = "every claim holds" if rep["ok"] else "**fails**: " + ", ".join(
            f"{c['claim']} ({c['where']})" for c in bad)
        lines += [f"**{key}** ({rep['controller']} / {rep['trigger']} trigger, run `{rep['run']}`): {verdict}.", "",
                  "| claim | label | where | holds | worst margin | at | note |", "|---|---|---|---|---|---|---|"]
        for c in rep["claims"]:
            at = c["at"]
            at = f"t = {at:.4g} s" if isinstance(at, (int, float)) else ("a state (report.json)" if at else "–")
            holds = "yes" if c["holds"] else ("no (informational)" if c["informational"] else "**NO**")
            lines.append(f"| {_cell(c['title'])} | {c['label']} | {c['where']} | {holds} | {fmt(c['margin'])} | "
                         f"{at} | {_cell(c['note'])} |")
        lines.append("")
        lines += [_figure(p, f"{key}: V, dV/dt and their claimed bounds") for p in rep["plots"]]
    return "\n".join(lines)


def section_differences(data, tables) -> str:
    lines = ["## 7. Differences from the published numbers, and their likely causes", "",
             "| topic | paper | elgen | finding |", "|---|---|---|---|"]
    for f in data["differences"]:
        lines.append(f"| {_cell(f['topic'])} | {_cell(f['paper'])} | {_cell(f['elgen'])} | {_cell(f['finding'])} |")
    lines += ["", "What the specs chose because the paper does not state it:", ""]
    for name, c in data["chosen"].items():
        if c["statement"] or c["keys"]:
            keys = ", ".join(f"`{k['key']} = {k['value']}`" for k in c["keys"])
            lines.append(f"- `{name}`: {c['statement'] or ''} {('Marked keys: ' + keys + '.') if keys else ''}".rstrip())
    lines.append("")
    return "\n".join(lines)


def section_reproduce(data, tables) -> str:
    return "\n".join(["## Reproduce", "", "```", "make paper            # or: elgen paper --out paper_report",
                      "elgen paper --quick   # 3 s horizons, for a quick look", "```", "",
                      "A single run: `elgen simulate specs/paper/one_link_state.toml --method dopri5`. The "
                      "numbers are in `report.json` (`tables`, `section_3b`, `simulations`, `sensitivity`, "
                      "`gain_design`, `differences`, `experiments`).", ""])


SECTIONS = (header, section_3b, section_dopri5, section_sensitivity, section_simulations, section_gains,
            section_verification, section_differences, section_reproduce)


def write_markdown(data: dict, tables: dict) -> str:
    return "\n".join(s for s in (section(data, tables) for section in SECTIONS) if s)
