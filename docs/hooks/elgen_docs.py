"""MkDocs hook of elgen's documentation site: pages whose content is generated from the code at build time.

A page holds a marker line and the hook replaces it:

    <!-- elgen:cli -->                      the command-line reference, from the argparse parsers
                                            (elgen.cli.reference.cli_markdown)
    <!-- elgen:include PATH LANG -->        the file PATH (relative to the repository) in a LANG code block,
                                            e.g. the C API headers as they are in the source tree
    <!-- elgen:include PATH -->             the Markdown file PATH itself (the changelog)

A marker that names a missing file stops the build: the site never shows a stale or empty section.
"""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
_CLI = re.compile(r"^<!-- elgen:cli -->$", re.M)
_INCLUDE = re.compile(r"^<!-- elgen:include (\S+)(?: (\w+))? -->$", re.M)


def _include(match: re.Match) -> str:
    path = ROOT / match.group(1)
    if not path.is_file():
        raise FileNotFoundError(f"elgen:include names {match.group(1)}, which is not a file of the repository")
    text = path.read_text().rstrip()
    return text if match.group(2) is None else f"```{match.group(2)}\n{text}\n```"


def on_page_markdown(markdown: str, page, config, files) -> str:
    if _CLI.search(markdown):
        from elgen.cli.reference import cli_markdown
        markdown = _CLI.sub(lambda _: cli_markdown(), markdown)
    return _INCLUDE.sub(_include, markdown)


def on_post_build(config) -> None:
    import logging
    pages = sorted(Path(config["site_dir"]).rglob("index.html"))
    logging.getLogger("mkdocs.hooks.elgen").info("elgen docs: %d pages in %s", len(pages), config["site_dir"])
