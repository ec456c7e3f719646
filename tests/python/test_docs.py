"""The documentation against the code: the parameter table is the core's list, every results page
opens with the command that regenerates it, every study has a page, and every relative link resolves."""

import pathlib
import re

import pytest

from pendulum_core import __main__ as cli
from pendulum_core import studies

ROOT = pathlib.Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
PAGES = [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]


def test_the_parameter_table_is_generated_from_the_cores_list(capsys):
    assert cli.main(["params", "--markdown"]) == 0
    table = capsys.readouterr().out
    text = (DOCS / "model.md").read_text()
    start = text.index("<!-- params table: python -m pendulum_core params --markdown -->\n")
    body = text[start:].split("\n", 1)[1].split("<!-- end params table -->")[0]
    assert body == table, "docs/model.md's table is stale: regenerate it with python -m pendulum_core params --markdown"
    assert len(table.splitlines()) == 2 + len(cli._core.param_fields())


@pytest.mark.parametrize("page", sorted((DOCS / "results").glob("*.md")), ids=lambda p: p.name)
def test_each_results_page_opens_with_its_command(page):
    lines = [ln for ln in page.read_text().splitlines() if ln.strip()]
    assert lines[0].startswith("# ") and lines[1].startswith("Regenerate: `"), page.name
    command = lines[1].split("`")[1]
    assert command.startswith(("python -m pendulum_core ", "python tools/bench/", "./build/train")), command
    m = re.match(r"python -m pendulum_core study (\S+)", command)
    if m:
        assert m.group(1) in studies.STUDIES


def test_every_study_is_regenerated_by_some_results_page():
    text = "\n".join(p.read_text() for p in (DOCS / "results").glob("*.md"))
    for name in studies.STUDIES:
        assert f"python -m pendulum_core study {name}" in text, name


def test_every_relative_link_resolves():
    bad = []
    for page in PAGES:
        text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if "://" in target or target.startswith("#"):
                continue
            path = (page.parent / target.split("#")[0]).resolve()
            if not path.exists():
                bad.append(f"{page.relative_to(ROOT)}: {target}")
    assert not bad, bad


def test_the_readme_points_the_way_and_stays_short():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 200
