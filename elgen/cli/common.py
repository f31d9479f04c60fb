"""Shared CLI pieces: the SPEC argument with ``--set`` overrides, tables, JSON output."""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any, Iterable

import numpy as np
from tabulate import tabulate


def add_spec_argument(parser: argparse.ArgumentParser, *, help_text: str = "spec file (TOML)") -> None:
    parser.add_argument("spec", metavar="SPEC", help=help_text)
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a dotted spec key, e.g. --set trigger.beta1=0.3 (repeatable)")


def load(args: argparse.Namespace):
    from ..spec import load_spec
    return load_spec(Path(args.spec), args.overrides)


def jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        return x if math.isfinite(x) else str(x)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj


def print_json(obj: Any) -> None:
    json.dump(jsonable(obj), sys.stdout, indent=2)
    sys.stdout.write("\n")


def print_table(rows: Iterable[Iterable[Any]], headers: list[str], title: str | None = None) -> None:
    if title:
        print(title)
    print(tabulate(list(rows), headers=headers, tablefmt="simple", disable_numparse=True))
    print()
