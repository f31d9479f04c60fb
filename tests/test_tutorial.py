"""The tutorial (docs/tutorial.md) executed as a reader would run it: every shell and Python block in one empty
folder holding only the URDF, every figure the page shows produced by the run. Plus the page runner's rules
on small pages of its own."""
from __future__ import annotations

import pytest

from conftest import ROOT
from docs_pages import BlockFailed, missing_figures, read_page, run_page

TUTORIAL = ROOT / "docs" / "tutorial.md"


def test_tutorial_runs_end_to_end(tmp_path):
    page = read_page(TUTORIAL)
    langs = [b.lang for b in page.blocks if b.runs]
    assert langs.count("bash") >= 6 and langs.count("python") >= 3
    commands = " ".join(b.code for b in page.blocks if b.lang == "bash")
    for step in ("elgen check fingers.toml --prove", "elgen design fingers.toml --recommend", "elgen simulate",
                 "elgen tune", "elgen fmu", "elgen cosim"):
        assert step in commands, step
    assert [p.name for p in page.setup] == ["fingeredu.urdf"]
    assert not (ROOT / "specs" / "agents" / "fingeredu.urdf").exists()      # a robot not in the catalogue

    work = tmp_path / "work"
    run_page(page, work)                                 # raises BlockFailed with the page's line
    assert len(page.timings) == len(langs)
    assert missing_figures(page, work) == []
    assert len(page.figures) == 5
    for image, _ in page.figures:                        # the site shows a figure of an earlier run of this page
        assert image.is_file() and image.read_bytes()[:4] == b"\x89PNG", image
    assert (work / "finger1_controller.fmu").is_file() and (work / "fingers_network.fmu").is_file()


def _page(tmp_path, text):
    path = tmp_path / "page.md"
    path.write_text(text)
    return read_page(path)


def test_runner_executes_blocks_in_order_and_shares_python_state(tmp_path):
    page = _page(tmp_path, """# t

<!-- setup: data.txt -->

```toml title="a.toml"
x = 1
```

```bash
cat a.toml data.txt > both.txt
```

```python
text = open("both.txt").read()
```

```text
not run: exit 1
```

```python
assert text == "x = 1\\nhello\\n", text
import matplotlib.pyplot as plt
plt.figure().savefig("fig.png")
```

```bash exit="3"
exit 3
```

![a figure](img/fig.png)
<!-- figure: fig.png -->
""")
    (tmp_path / "data.txt").write_text("hello\n")
    run_page(page, tmp_path / "w")
    assert [lang for _, lang, _ in page.timings] == ["toml", "bash", "python", "python", "bash"]
    assert missing_figures(page, tmp_path / "w") == []


def test_runner_names_the_failing_block(tmp_path):
    page = _page(tmp_path, "# t\n\n```bash\ntrue\n```\n\n```bash\necho before; false; echo after\n```\n")
    with pytest.raises(BlockFailed, match=r"page\.md:7: bash block exited 1 \(expected 0\)") as err:
        run_page(page, tmp_path / "w")
    assert "--- stdout\nbefore\n\n--- stderr" in str(err.value)          # stopped at the failing command
    page = _page(tmp_path, "```python\nraise ValueError('boom')\n```\n")
    with pytest.raises(BlockFailed, match=r"page\.md:1: python block raised ValueError: boom"):
        run_page(page, tmp_path / "w")


def test_runner_reports_a_figure_not_drawn(tmp_path):
    page = _page(tmp_path, "```bash\necho 'not a png' > fig.png\n```\n\n![f](f.png)\n<!-- figure: fig.png -->\n"
                           "![g](g.png)\n<!-- figure: none.png -->\n")
    run_page(page, tmp_path / "w")
    assert missing_figures(page, tmp_path / "w") == ["fig.png", "none.png"]
