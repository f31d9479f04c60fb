"""The certificate's standing of elgen tune's points equals `elgen design --json` on them, and
--certified-only simulates only certified gains."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pandas as pd
import pytest

import elgen
from elgen.tune.standing import standing_from_design_json

from conftest import PAPER, ROOT

SIM2 = PAPER / "sim2_directed.toml"
# around the certified set of Simulation 2 (mu_min = 25.0 at beta = 0 by the LMI certificate, 45.7 by the
# chain's); omega's rate varies too: like mu and the betas it enters no design context
BOX = ["controller.mu=15:100", "trigger.beta1=0.05:0.7", "trigger.beta2=0.05:0.7", "trigger.omega.rate=0.1:1"]


def _design_json(overrides: dict) -> subprocess.Popen:
    args = [sys.executable, "-m", "elgen", "design", str(SIM2), "--json"]
    for k, v in overrides.items():
        args += ["--set", f"{k}={v!r}"]
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT)


def test_certified_only_and_the_standing_equals_elgen_design_json(client, tmp_path):
    """--certified-only draws inside the certified set (elgen.tune.shaped): every proposal is simulated and
    certified, none rejected; each point's standing is `elgen design --json`'s."""
    res = elgen.tune(SIM2, vary=BOX, horizon=5.0, samples=6, batch=3, seed=0, certified_only=True, out=tmp_path,
                     client=client, plots=False)
    pts = res.points
    simulated = pts[pts["status"] != "not_certified"]
    assert len(simulated) == 6 == len(pts) and simulated["certified"].all()      # no rejection
    assert (simulated["standing"] == "conditional").all()          # k_m, k_M, k_C, k_g are estimates
    assert set(simulated["certifier"]) <= {"corollary2", "direct", "lmi"}
    ran = pd.concat([pd.read_csv(f) for f in sorted((tmp_path / "batches").glob("b*/results.csv"))])
    assert sorted(ran["candidate"]) == sorted(simulated["candidate"])
    ctx = elgen.design(elgen.load_spec(SIM2))
    assert (simulated["controller.mu"] >= ctx.certifiers["lmi"]["mu_min"]).all()  # mapped above the certified μ_min
    assert res.summary["this_run"]["designs"] == 1          # one context, made at the first proposal
    # sampled points against the command line
    keys = [b.split("=")[0] for b in BOX]
    picks = [pts[pts["candidate"] > 0].iloc[0]]
    procs = [_design_json({k: float(p[k]) for k in keys}) for p in picks]
    for p, proc in zip(picks, procs):
        out, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err
        want = standing_from_design_json(json.loads(out))
        got = {k: p[k] for k in ("certified", "standing", "certifier", "failing")}
        got["certified"] = bool(got["certified"])
        got["failing"] = "" if pd.isna(got["failing"]) else got["failing"]
        assert got == want, (p["candidate"], got, want)
