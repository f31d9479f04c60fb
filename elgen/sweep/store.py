"""The results table of a sweep: one row per sample, appended as results arrive, resumable.

``results.csv`` is appended one complete line at a time (flushed and fsynced) by the single client
process, so a crash loses at most the line being written, and a rerun skips every sample whose id
is already there. ``plan.json`` records what the folder is for: a rerun with a different plan is
refused. ``finalize`` writes ``results.parquet`` atomically (temporary file, then rename).
"""
from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

import pandas as pd

from ..errors import SpecError
from .plan import Plan

METRICS = ["status", "converged", "events_total", "events_per_agent", "min_inter_event_time",
           "max_position_error", "max_velocity", "steps", "wall_time_s", "error"]


def atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


class ResultStore:
    def __init__(self, out: Path, plan: Plan, spec_name: str):
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.csv_path = self.out / "results.csv"
        self.value_columns = sorted({k for s in plan.points for k in s.values})
        self.columns = ["id", "index", *self.value_columns, *METRICS]
        self._check_plan(plan, spec_name)
        self._repair_tail()

    # -- plan identity -------------------------------------------------------------------------
    def _check_plan(self, plan: Plan, spec_name: str) -> None:
        desc = {"spec": spec_name, **plan.describe()}
        path = self.out / "plan.json"
        if path.exists():
            try:
                old = json.loads(path.read_text())
            except json.JSONDecodeError:
                old = None
            if old is not None and (old.get("ids") != desc["ids"] or old.get("spec") != spec_name):
                raise SpecError(f"'{self.out}' holds the results of a different sweep (spec "
                                f"{old.get('spec')!r}, {old.get('n_points')} samples); use a new --out folder "
                                "or remove it", file="command line", key="--out")
        atomic_write_text(path, json.dumps(desc, indent=1, default=str))

    def _repair_tail(self) -> None:
        """Drop a half-written last line left by a crash, so appends start on a clean line."""
        if not self.csv_path.exists():
            return
        raw = self.csv_path.read_bytes()
        if raw and not raw.endswith(b"\n"):
            cut = raw.rfind(b"\n") + 1
            with open(self.csv_path, "r+b") as f:
                f.truncate(cut)

    # -- rows ----------------------------------------------------------------------------------
    def done_ids(self) -> set[str]:
        if not self.csv_path.exists():
            return set()
        with open(self.csv_path, newline="") as f:
            reader = csv.DictReader(f)
            if reader.fieldnames != self.columns:
                raise SpecError(f"'{self.csv_path}' has columns {reader.fieldnames}, expected {self.columns}; "
                                "it belongs to another sweep", file="command line", key="--out")
            return {row["id"] for row in reader if row.get("status")}

    def append(self, row: dict) -> None:
        new = not self.csv_path.exists() or self.csv_path.stat().st_size == 0
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=self.columns, extrasaction="ignore", lineterminator="\n")
        if new:
            w.writeheader()
        w.writerow({k: _cell(row.get(k)) for k in self.columns})
        with open(self.csv_path, "a", newline="") as f:
            f.write(buf.getvalue())
            f.flush()
            os.fsync(f.fileno())

    def table(self) -> pd.DataFrame:
        if not self.csv_path.exists():
            return pd.DataFrame(columns=self.columns)
        df = pd.read_csv(self.csv_path, dtype={"id": str, "error": str, "status": str})
        df = df.drop_duplicates(subset="id", keep="first").sort_values("index").reset_index(drop=True)
        if "events_per_agent" in df:
            df["events_per_agent"] = df["events_per_agent"].apply(
                lambda s: json.loads(s) if isinstance(s, str) and s.startswith("[") else s)
        return df

    def finalize(self) -> pd.DataFrame:
        df = self.table()
        out = df.copy()
        out["events_per_agent"] = out["events_per_agent"].apply(
            lambda v: json.dumps(v) if isinstance(v, list) else v)
        tmp = self.out / f".results.parquet.tmp-{os.getpid()}"
        out.to_parquet(tmp, index=False)
        os.replace(tmp, self.out / "results.parquet")
        return df


def _cell(v):
    if isinstance(v, (list, tuple)):
        return json.dumps(list(v))
    if v is None:
        return ""
    return v
