"""Run a documentation page: its code blocks in order, in one working folder, as a reader would.

    python tests/docs_pages.py docs/tutorial.md [--work DIR] [--figures DIR]

What a page's fenced blocks do:

- ```` ```bash ````: run by ``bash -euo pipefail`` in the working folder; it must exit 0, or the code the
  fence names (```` ```bash exit="1" ````).
- ```` ```python ````: executed in one namespace shared by all the page's Python blocks, in the working folder
  (matplotlib draws off screen).
- ```` ```toml title="NAME" ```` (any language with a ``title``): the block's text is written to the file NAME
  in the working folder: the file the reader is asked to save.
- anything else (``text``, a block without a title): shown, not run.

Page markers (HTML comments, invisible on the site):

- ``<!-- setup: PATH -->``: PATH (relative to the page) is copied into the working folder first, as the
  reader downloads it.
- ``<!-- figure: PRODUCED -->`` right after an image ``![...](IMAGE)``: the run must produce the file PRODUCED
  (relative to the working folder); with ``--figures`` it is copied over IMAGE, so the page shows what the
  run drew.

A failing block stops the run with the page's line number of that block, its output and its exit code.
"""
from __future__ import annotations

import argparse
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

_FENCE = re.compile(r"^```(\w+)?([^\n]*)\n(.*?)^```\s*$", re.M | re.S)
_ATTR = re.compile(r'(\w+)="([^"]*)"')
_SETUP = re.compile(r"^<!-- setup: (\S+) -->$", re.M)
_FIGURE = re.compile(r"!\[[^\]]*\]\(([^)\s]+)\)\s*\n<!-- figure: (\S+) -->")


@dataclass
class Block:
    lang: str
    attrs: dict
    code: str
    line: int                         # 1-based line of the opening fence in the page

    @property
    def runs(self) -> bool:
        return self.lang in ("bash", "python") or "title" in self.attrs


@dataclass
class Page:
    path: Path
    blocks: list[Block]
    setup: list[Path]
    figures: list[tuple[Path, str]]   # (the image in the docs, the file the run produces)
    timings: list[tuple[int, str, float]] = field(default_factory=list)


def read_page(path: Path) -> Page:
    text = path.read_text()
    blocks = [Block(m.group(1) or "", dict(_ATTR.findall(m.group(2))), m.group(3), text.count("\n", 0, m.start()) + 1)
              for m in _FENCE.finditer(text)]
    setup = [path.parent / p for p in _SETUP.findall(text)]
    figures = [(path.parent / image, produced) for image, produced in _FIGURE.findall(text)]
    return Page(path, blocks, setup, figures)


class BlockFailed(RuntimeError):
    pass


def _run_bash(block: Block, page: Page, work: Path, env: dict) -> None:
    expected = int(block.attrs.get("exit", "0"))
    proc = subprocess.run(["bash", "-euo", "pipefail", "-c", block.code], cwd=work, env=env, capture_output=True,
                          text=True)
    sys.stdout.write(proc.stdout)
    sys.stdout.write(proc.stderr)
    if proc.returncode != expected:
        raise BlockFailed(f"{page.path}:{block.line}: bash block exited {proc.returncode} (expected {expected}):\n"
                          f"{block.code}\n--- stdout\n{proc.stdout[-4000:]}\n--- stderr\n{proc.stderr[-4000:]}")


def _run_python(block: Block, page: Page, namespace: dict) -> None:
    try:
        exec(compile(block.code, f"{page.path}:{block.line}", "exec"), namespace)
    except BaseException as exc:
        import traceback
        raise BlockFailed(f"{page.path}:{block.line}: python block raised {type(exc).__name__}: {exc}\n"
                          f"{block.code}\n{traceback.format_exc()}") from exc


def run_page(page: Page, work: Path) -> Page:
    """Run every block of ``page`` in ``work`` (created if needed); raises BlockFailed; returns the page with
    the wall time of each block."""
    work.mkdir(parents=True, exist_ok=True)
    for src in page.setup:
        shutil.copy(src, work / src.name)
    env = dict(os.environ, MPLBACKEND="Agg")
    os.environ["MPLBACKEND"] = "Agg"
    namespace = {"__name__": "__docs_page__"}
    cwd = os.getcwd()
    os.chdir(work)
    try:
        for block in page.blocks:
            if not block.runs:
                continue
            t0 = time.perf_counter()
            if "title" in block.attrs:
                (work / block.attrs["title"]).write_text(block.code)
            elif block.lang == "bash":
                _run_bash(block, page, work, env)
            else:
                _run_python(block, page, namespace)
            page.timings.append((block.line, block.lang, time.perf_counter() - t0))
    finally:
        os.chdir(cwd)
    return page


def missing_figures(page: Page, work: Path) -> list[str]:
    """The figures the page promises that the run did not produce as PNG files."""
    bad = []
    for _, produced in page.figures:
        f = work / produced
        if not f.is_file() or f.read_bytes()[:8] != b"\x89PNG\r\n\x1a\n":
            bad.append(produced)
    return bad


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Run a documentation page's code blocks (see the module docstring).")
    ap.add_argument("page", type=Path)
    ap.add_argument("--work", type=Path, default=None, help="working folder (default: a new temporary folder)")
    ap.add_argument("--figures", action="store_true", help="copy the produced figures over the page's images")
    args = ap.parse_args(argv)
    page = read_page(args.page)
    work = args.work or Path(tempfile.mkdtemp(prefix="elgen-docs-"))
    try:
        run_page(page, work.resolve())
    except BlockFailed as exc:
        print(exc, file=sys.stderr)
        return 1
    for line, lang, dt in page.timings:
        print(f"{args.page}:{line}: {lang} {dt:.1f} s", file=sys.stderr)
    bad = missing_figures(page, work)
    if bad:
        print(f"figures not produced: {', '.join(bad)}", file=sys.stderr)
        return 1
    if args.figures:
        for image, produced in page.figures:
            image.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(work / produced, image)
            print(f"{image} <- {shlex.quote(str(work / produced))}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
