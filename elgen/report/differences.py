"""The account of every difference from the published numbers and its likely cause, computed from the
report's data (the published values, elgen's runs, the sensitivity runs, the gain design): each finding
says what the paper has, what elgen has, and what the numbers suggest."""
from __future__ import annotations

import math

from .published import TRIGGER_NAMES, TRIGGERS
from .verification import failing_claims


def _rng(values) -> str:
    v = [x for x in values if x is not None]
    if not v:
        return "–"
    lo, hi = min(v), max(v)
    return f"{lo:.4g}" if math.isclose(lo, hi, rel_tol=1e-12) else f"{lo:.4g} – {hi:.4g}"


def _pct(x: float, sign: bool = True) -> str:
    v = 100 * x
    return (f"{v:+.0f} %" if sign else f"{v:.0f} %") if abs(v) >= 100 else (f"{v:+.3g} %" if sign else f"{v:.3g} %")


def _rank_correlation(pairs: list) -> float | None:
    """Spearman's ρ of (x, y) pairs (None with fewer than 4 or a constant variable)."""
    pairs = [(x, y) for x, y in pairs if x is not None and y is not None]
    if len(pairs) < 4:
        return None
    from scipy.stats import spearmanr
    x, y = zip(*pairs)
    if len(set(x)) < 2 or len(set(y)) < 2:
        return None
    return float(spearmanr(x, y).statistic)


def _finding(topic: str, paper: str, elgen: str, finding: str, **numbers) -> dict:
    return {"topic": topic, "paper": paper, "elgen": elgen, "finding": finding, "numbers": numbers}


def _sens(data: dict, trig: str) -> list[tuple[str, dict]]:
    rows = (data.get("sensitivity") or {}).get("rows", [])
    return [(r["variation"], r["triggers"][trig]) for r in rows if "error" not in r["triggers"][trig]]


def _events_findings(data: dict) -> list[dict]:
    pub, one = data["published"], data["section_3b"]["rk4"]
    out = []
    for trig in TRIGGERS:
        run = one.get(trig)
        if run is None:
            continue
        name, p_tot, e_tot = TRIGGER_NAMES[trig], pub["events_total"][trig], run["events"]["total"]
        sens = _sens(data, trig)
        totals = [(k, d["total"]) for k, d in sens]
        text = f"elgen has {e_tot / p_tot:.3g} × the paper's events."
        nums = {"paper_total": p_tot, "elgen_total": e_tot, "ratio": e_tot / p_tot}
        if len(totals) > 1:
            lo, hi = min(t for _, t in totals), max(t for _, t in totals)
            best = min(totals, key=lambda kv: abs(math.log(max(kv[1], 1) / p_tot)))
            inside = lo <= p_tot <= hi
            text += (f" Over the {len(totals)} parameter sets of the sensitivity table the total ranges over "
                     f"{lo} – {hi}, which {'contains' if inside else 'does not contain'} the paper's {p_tot}; "
                     f"closest: {best[0]} ({best[1]}).")
            nums.update(sensitivity_range=[lo, hi], paper_inside=inside, closest=best[0], closest_total=best[1])
        out.append(_finding(f"Table II, {name} total", str(p_tot), str(e_tot), text, **nums))
    # the paper's qualitative claim: the MTF has the fewest events
    tot = {t: one[t]["events"]["total"] for t in TRIGGERS if one.get(t)}
    if len(tot) == 3:
        fewest = min(tot, key=tot.get) == "mixed"
        n_sets, n_mixed = 0, 0
        for r in (data.get("sensitivity") or {}).get("rows", []):
            tr = r["triggers"]
            if all("error" not in tr[t] for t in TRIGGERS):
                n_sets += 1
                n_mixed += min(TRIGGERS, key=lambda t: tr[t]["total"]) == "mixed"
        ptot = pub["events_total"]
        out.append(_finding("Table II, ordering",
                            " < ".join(f"{TRIGGER_NAMES[t]} {ptot[t]}" for t in sorted(ptot, key=ptot.get)),
                            " < ".join(f"{TRIGGER_NAMES[t]} {tot[t]}" for t in sorted(tot, key=tot.get)),
                            f"The paper's conclusion that the MTF needs the fewest events "
                            f"{'holds' if fewest else 'does not hold'} in elgen's run"
                            + (f", and in {n_mixed} of {n_sets} parameter sets of the sensitivity table."
                               if n_sets else "."), holds=fewest, sets=n_sets, sets_mixed_fewest=n_mixed))
    return out


def _delta_findings(data: dict) -> list[dict]:
    pub, one = data["published"], data["section_3b"]["rk4"]
    h = pub["step"]
    out = []
    st = one.get("state")
    if st:
        d = st["events"]["min_inter_event_time"]
        at_h = sum(1 for x in d if x is not None and math.isclose(x, h, rel_tol=1e-9))
        out.append(_finding("Table III, SDTF", f"Δ_i = h = {h:g} s for all {len(d)} agents", _rng(d),
                            f"{at_h} of {len(d)} agents have Δ_i = h in elgen too: the state trigger fires at "
                            f"consecutive steps (see the dense-triggering table).", agents_at_h=at_h))
    tm = one.get("time")
    if tm:
        d = tm["events"]["min_inter_event_time"]
        sens = _sens(data, "time")
        smallest = min(((k, v["min_delta"]) for k, v in sens if v["min_delta"] is not None), key=lambda kv: kv[1],
                       default=None)
        text = (f"elgen's smallest Δ_i is {min(x for x in d if x is not None) / h:.3g} h: with the CHOSEN "
                "parameters the TDTF never fires at consecutive steps.")
        if smallest:
            text += f" The smallest Δ over the sensitivity table is {smallest[1]:.4g} s = {smallest[1] / h:.3g} h " \
                    f"({smallest[0]})."
        rho = _rank_correlation([(v["total"], v["final_velocity"]) for _, v in sens])
        if rho is not None:
            text += (f" Over the sensitivity table the TDTF total rises with how far the loop still is from rest "
                     f"at the end (Spearman ρ = {rho:.2f} between the total and max‖q̇_i(t_end)‖): a loop that "
                     "still moves when the threshold κe^{−εt} has become small triggers densely, which is what the "
                     "paper's Table III shows; its loop was probably slower than elgen's (α and the inertia are "
                     "not stated)." if rho > 0.5 else
                     f" Over the sensitivity table the TDTF total and max‖q̇_i(t_end)‖ are not clearly related "
                     f"(Spearman ρ = {rho:.2f}).")
        out.append(_finding("Table III, TDTF", f"Δ_i = h = {h:g} s for all agents", _rng(d), text,
                            smallest_sensitivity=smallest, spearman_total_final_velocity=rho))
    mx = one.get("mixed")
    if mx:
        d = mx["events"]["min_inter_event_time"]
        p = pub["min_inter_event_time"]["mixed"]
        k_e = sum(1 for x in d if x is not None and x > h * (1 + 1e-9))
        k_p = sum(1 for x in p if x > h * (1 + 1e-9))
        out.append(_finding("Table III, MTF", _rng(p), _rng(d),
                            f"Δ_i > h for {k_p} of {len(p)} agents in the paper and {k_e} of {len(d)} in elgen (the "
                            f"paper's evidence that the MTF excludes Zeno behaviour); the values themselves differ "
                            f"(per-agent ratio elgen/paper {_rng([a / b for a, b in zip(d, p) if a is not None])}).",
                            paper_above_h=k_p, elgen_above_h=k_e))
    return out


def _t_delta_findings(data: dict) -> list[dict]:
    pub, one = data["published"], data["section_3b"]["rk4"]
    out = []
    dense = data["section_3b"].get("dense_triggering")
    st = one.get("state")
    if st and dense:
        td = st["events"]["t_delta"]
        near = []
        for i, a in enumerate(dense["agents"]):
            zc = a["zero_crossings"]
            if td[i] is not None and zc:
                near.append(min(abs(z - td[i]) for z in zc))
        tol = 2 * dense["output_step"]
        k = sum(1 for x in near if x <= tol)
        out.append(_finding("Table IV, SDTF", _rng(pub["t_delta"]["state"]), _rng(td),
                            f"In elgen {k} of {len(td)} t_Δi lie within {tol:g} s of a zero-crossing of v_i "
                            f"(largest distance {max(near):.2g} s): the paper's explanation. Which crossing comes "
                            "first depends on the initial states and the inertia, which the paper does not state "
                            "for the one-link runs, so the times themselves differ.",
                            near_crossing=k, max_distance=max(near) if near else None))
    tm = one.get("time")
    if tm:
        td = tm["events"]["t_delta"]
        T = pub["t_end"]
        p = pub["t_delta"]["time"]
        sens = _sens(data, "time")
        latest = max(((k, v["t_delta_range"]) for k, v in sens if v["t_delta_range"]), key=lambda kv: kv[1][0],
                     default=None)
        t_run = tm["t_final"]
        text = (f"The paper's t_Δi are in the last {100 * (T - min(p)) / T:.2g} % of its {T:g} s run (dense "
                f"triggering as consensus is approached); elgen's are at {_rng(td)} s of its {t_run:g} s run.")
        if latest:
            v = dict(sens)
            base, late = v.get("chosen"), v[latest[0]]
            text += (f" In the sensitivity table the latest are {latest[1][0]:.4g} – {latest[1][1]:.4g} s "
                     f"({latest[0]}, max‖q̇_i(t_end)‖ = {late['final_velocity']:.2g}"
                     + (f" against {base['final_velocity']:.2g} with the CHOSEN values" if base else "") + ").")
        out.append(_finding("Table IV, TDTF", _rng(p), _rng(td), text, latest_sensitivity=latest))
    mx = one.get("mixed")
    if mx:
        out.append(_finding("Table IV, MTF", _rng(pub["t_delta"]["mixed"]), _rng(mx["events"]["t_delta"]),
                            "Where the minimum of a non-dense trigger falls is sensitive to every parameter (see "
                            "the t_Δ ranges of the sensitivity table); no single cause can be read off."))
    return out


def _method_findings(data: dict) -> list[dict]:
    s3 = data["section_3b"]
    out = []
    for trig in ("time", "mixed"):
        a, b = s3["rk4"].get(trig), s3["dopri5"].get(trig)
        if not a or not b or b["status"] != "ok":
            continue
        ta, tb = a["events"]["total"], b["events"]["total"]
        da = [x for x in a["events"]["min_inter_event_time"]]
        db = [x for x in b["events"]["min_inter_event_time"]]
        rel = [abs(y - x) / x for x, y in zip(da, db) if x and y is not None]
        change = (tb - ta) / ta
        gap = (data["published"]["events_total"][trig] - ta) / ta
        text = (f"dopri5 (event times not quantised to h) changes the total by {_pct(change)} and Δ_i by at "
                f"most {_pct(max(rel, default=0.0), sign=False)}; the paper's total differs from elgen's rk4 one by "
                f"{_pct(gap)}")
        text += (": the integration method does not explain that difference." if abs(change) < abs(gap) / 2 else ".")
        out.append(_finding(f"Integration method, {TRIGGER_NAMES[trig]}", "MATLAB, fixed step h",
                            f"rk4 {ta} events, dopri5 {tb}", text,
                            total_change=change, paper_gap=gap, max_delta_change=max(rel, default=0.0)))
    z = s3.get("zeno")
    if z:
        cross = z.get("reference_crossing")
        dist = abs(cross - z["time"]) if cross is not None else None
        out.append(_finding("Integration method, SDTF", "Δ_i = h (\"Zeno behaviour occurs at the time instants "
                            "that v_i(t) crosses 0\")",
                            f"dopri5 stops zeno_suspected at t = {z['time']:.6g} s (agent {z['agent']})",
                            f"With event times located on the dense output, agent {z['agent']}'s inter-event "
                            f"times shrink below {data['section_3b']['zeno_min_interval']:g} s "
                            f"({z['events_in_last_window']} events in the last {z['window'] * 1e3:g} ms, "
                            f"v_i = {z['velocity_at_stop']:.2g} there)"
                            + (f", {dist:.2g} s from the rk4 run's zero-crossing of v_{z['agent']}"
                               f" (t = {cross:.6g} s)" if dist is not None else "")
                            + ": the rk4 minimum Δ_i = h is the step size bounding an accumulation of events, i.e. "
                            "genuine Zeno behaviour at a velocity zero-crossing, as the paper says.",
                            stop_time=z["time"], crossing=cross, distance=dist))
    return out


def _simulation_findings(data: dict) -> list[dict]:
    out = []
    for name, d in data["simulations"].items():
        s, long = d.get("summary"), d.get("long")
        if not s:
            continue
        pos = s["final"]["max_position_error"]
        dmin = min((x for x in s["events"]["min_inter_event_time"] if x is not None), default=None)
        text = f"At t = {s['t_final']:g} s the followers are still up to {pos:.2g} rad from the leader"
        if long and long.get("time") is not None:
            text += (f"; max‖q_i − q_0‖ and max‖q̇_i‖ stay below {long['tol']:g} from t = {long['time']:.4g} s "
                     f"(run to {long['t_final']:g} s).")
        elif long:
            text += f"; consensus to {long['tol']:g} is not reached within the {long['t_final']:g} s run."
        else:
            text += "."
        if dmin is not None and s.get("step"):
            text += (f" Smallest inter-event time {dmin:.3g} s = {dmin / s['step']:.3g} h"
                     + (" (events at consecutive or near-consecutive steps: dense triggering)."
                        if dmin <= 2 * s["step"] * (1 + 1e-9) else "."))
        out.append(_finding(f"{name}: convergence", "figures only (their image files are not in the LaTeX source)",
                            f"{s['events']['total']} events in {s['t_final']:g} s", text, position_error=pos,
                            consensus_time=(long or {}).get("time")))
    return out


def _gain_findings(data: dict) -> list[dict]:
    g = data.get("gain_design")
    if not g or "error" in g:
        return []
    p = g["published"]
    if g["certified_at_published"]:
        text = f"The paper's gains lie in the certified set (μ = {p['mu']:g} ≥ μ*_6 = {g['mu6_published_betas']:.4g})."
    else:
        text = (f"The paper's gains are outside the certified set: μ = {p['mu']:g} is {g['ratio_mu_min']:.3g} times "
                f"below μ_min and {g['ratio_mu6']:.3g} times below the smallest μ certified with β1 = "
                f"{p['beta1']:g}, β2 = {p['beta2']:g}")
        if g["mu5"] is not None and p["mu"] <= g["mu5"]:
            text += (f"; it is even below μ*_5 = {g['mu5']:.4g}, where the Lyapunov function of the proof stops "
                     "being positive definite")
        text += "."
        long = (data["simulations"].get("sim2") or {}).get("long") or {}
        if long.get("time") is not None:
            text += (f" The closed loop with these gains converges all the same (to {long['tol']:g} at "
                     f"t = {long['time']:.4g} s): the theorem's conditions are sufficient, and conservative.")
    return [_finding("Simulation 2 gains", f"μ = {p['mu']:g}, β1 = {p['beta1']:g}, β2 = {p['beta2']:g}",
                     f"certified: μ ≥ {g['mu_min']:.4g} (β → 0); {g['mu6_published_betas']:.4g} at the paper's β",
                     text, ratio_mu_min=g["ratio_mu_min"], ratio_mu6=g["ratio_mu6"])]


def _verification_findings(data: dict) -> list[dict]:
    out = []
    for key, rep in (data.get("verification") or {}).items():
        bad = failing_claims(rep)
        if "error" in rep or not bad:
            continue
        parts = []
        for c in bad:
            at = f", worst at t = {c['at']:.4g} s" if isinstance(c["at"], (int, float)) else ""
            where = "along the run" if c["where"] == "trajectory" else "in state space"
            parts.append(f"{c['title']} (eq. {c['label']}) fails {where} (relative margin {c['margin']:.3g}{at})")
        long = (data["simulations"].get(key) or {}).get("long") or {}
        tail = (f"the run converges all the same (consensus at t = {long['time']:.4g} s), but the proof's argument "
                "does not cover it with these gains." if long.get("time") is not None else
                "the proof's argument does not cover this run with these gains.")
        out.append(_finding(f"{key}: proof's claims", "the theorem's argument covers the run",
                            f"{len(bad)} claim check(s) fail", "; ".join(parts) + ": " + tail,
                            failing=[[c["claim"], c["where"]] for c in bad]))
    return out


def differences(data: dict) -> list[dict]:
    """Every finding, in the order of the report's sections."""
    return (_events_findings(data) + _delta_findings(data) + _t_delta_findings(data) + _method_findings(data)
            + _simulation_findings(data) + _gain_findings(data) + _verification_findings(data))
