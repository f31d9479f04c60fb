"""The documentation site: `mkdocs build --strict` succeeds (no broken link, reference or include), the CLI
reference lists every argument of every subcommand, the API reference renders every public name, the C API
page every function of the two hand-written headers."""
from __future__ import annotations

import argparse
import importlib.util
import os
import re
import subprocess
import sys

import pytest

import elgen
from conftest import ROOT

pytest.importorskip("mkdocs")
pytest.importorskip("mkdocstrings")

HEADERS = [ROOT / "elgen/codegen/csrc/elgen_api.h", ROOT / "elgen/codegen/csrc/elgen_controller.h"]


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1", PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(ROOT / "mkdocs.yml"),
                           "-d", str(out)], capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "WARNING" not in proc.stderr, proc.stderr
    return out


def _text(path) -> str:
    return path.read_text()


def test_strict_build_has_every_nav_page(site):
    import yaml

    class _Loader(yaml.SafeLoader):
        pass
    _Loader.add_multi_constructor("", lambda loader, suffix, node: None)   # !!python/name tags of extensions
    nav = yaml.load((ROOT / "mkdocs.yml").read_text(), Loader=_Loader)["nav"]

    def pages(items):
        for item in items:
            for value in item.values():
                yield from (pages(value) if isinstance(value, list) else [value])
    listed = list(pages(nav))
    assert len(listed) >= 20
    for md in listed:
        html = site / (md[:-3] + "/index.html" if md != "index.md" else "index.html")
        assert html.is_file(), md
    on_disk = {p.relative_to(ROOT / "docs").as_posix() for p in (ROOT / "docs").rglob("*.md")}
    assert on_disk == set(listed)                   # every page is in the navigation


def test_cli_page_lists_every_argument(site):
    from elgen.cli.reference import subcommands
    html = _text(site / "reference/cli/index.html")
    for name, parser in subcommands().items():
        assert f'id="elgen-{name}"' in html, name
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            for flag in action.option_strings:
                assert flag in html, (name, flag)


def test_python_page_renders_every_public_name(site):
    html = _text(site / "reference/python/index.html")
    ids = set(re.findall(r'id="(elgen\.[\w.]+)"', html))
    for name in elgen.__all__:
        if name == "__version__":
            continue
        assert any(i.endswith("." + name) for i in ids), name
    for i in ("elgen.sim.simulate.simulate", "elgen.design.api.design", "elgen.tune.api.tune"):
        assert i in ids
    assert "with the compiled driver" in html        # simulate's docstring, rendered


def test_c_api_page_shows_every_function_of_the_headers(site):
    html = _text(site / "reference/c-api/index.html")
    for header in HEADERS:
        for fn in re.findall(r"\b(elgen_\w+)\(", header.read_text()):
            assert fn in html, (header.name, fn)


def test_cli_reference_is_built_from_the_parsers():
    from elgen.cli import COMMANDS
    from elgen.cli.reference import cli_markdown, command_markdown, subcommands
    md = cli_markdown()
    assert [m for m in re.findall(r"^## `elgen (\w+)`", md, re.M)] == COMMANDS
    design = command_markdown("design", subcommands()["design"])
    assert "`--evaluations N` | `40` |" in design and "`--recommend`" in design
    assert "&lt;name&gt;" in md and "<name>" not in md.replace("`", "")   # no stray HTML tags


def test_hook_refuses_a_missing_include():
    spec = importlib.util.spec_from_file_location("elgen_docs_hook", ROOT / "docs/hooks/elgen_docs.py")
    hook = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hook)
    text = hook.on_page_markdown("a\n<!-- elgen:include elgen/codegen/csrc/elgen_api.h c -->\nb", None, None, None)
    assert text.startswith("a\n```c\n/*") and "elgen_simulate" in text
    with pytest.raises(FileNotFoundError, match="no_such.h"):
        hook.on_page_markdown("<!-- elgen:include no_such.h c -->", None, None, None)


def test_readme_is_the_front_door():
    import shlex
    from pathlib import Path

    from elgen.cli import build_parser
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 150
    for target in re.findall(r"\]\(([^)#\s]+)\)", text):               # every link into the repository holds
        if not target.startswith("http"):
            assert (ROOT / target).exists(), target
    blocks = re.findall(r"^```\n(.*?)^```", text, re.M | re.S)
    lines = [ln.split("#", 1)[0].strip() for b in blocks for ln in b.splitlines()]
    commands = [shlex.split(ln)[1:] for ln in lines if ln.startswith("elgen ")]
    assert len(commands) >= 10
    parser = build_parser()
    for argv in commands:                                               # each parses as the command it shows
        args = parser.parse_args(argv)
        if getattr(args, "spec", None) and args.command != "verify":
            assert Path(ROOT / args.spec).is_file(), argv
