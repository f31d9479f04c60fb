"""What a paper spec chose because the paper does not state it: the sentence of its header comment that
starts with ``CHOSEN`` and the keys marked ``# chosen`` inline (read from the TOML text, so the report
quotes the spec files rather than repeating them)."""
from __future__ import annotations

import re
from pathlib import Path

_TABLE = re.compile(r"^\s*\[([A-Za-z0-9_.]+)\]\s*(#.*)?$")
_KEY = re.compile(r"^\s*([A-Za-z0-9_]+)\s*=\s*(.*?)\s*#\s*(chosen\b.*)$", re.IGNORECASE)


def _header_comment(lines: list[str]) -> str:
    text = []
    for line in lines:
        s = line.strip()
        if not s.startswith("#"):
            break
        text.append(s.lstrip("#").strip())
    return " ".join(text)


ABBREVIATIONS = ("Fig.", "eq.", "Eq.", "e.g.", "i.e.", "cf.", "Sec.")


def _sentence(text: str) -> str:
    """``text`` up to its first full stop (one followed by a space or the end, not an abbreviation's)."""
    for m in re.finditer(r"\.(\s|$)", text):
        if not any(text[:m.start() + 1].endswith(a) for a in ABBREVIATIONS):
            return text[:m.start() + 1]
    return text


def chosen(path: str | Path) -> dict:
    """{'statement': the CHOSEN sentence of the header (or None), 'keys': [{key, value, comment}]}."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    header = _header_comment(lines)
    statement = None
    k = header.find("CHOSEN")
    if k >= 0:
        statement = _sentence(header[k:])
    keys, table = [], ""
    for line in lines:
        mt = _TABLE.match(line)
        if mt:
            table = mt.group(1)
            continue
        mk = _KEY.match(line)
        if mk:
            name = f"{table}.{mk.group(1)}" if table else mk.group(1)
            keys.append({"key": name, "value": mk.group(2), "comment": mk.group(3)})
    return {"statement": statement, "keys": keys}
