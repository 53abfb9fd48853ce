"""The documentation: the site builds with warnings as errors, its links resolve, every public module is in
the API reference, and every results page was written by the script that measures it."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DOCS = REPO / "docs"
PACKAGES = ("infante_core", "infante_ros", "infante_sim", "infante_control", "infante_bag", "infante_nav",
            "infante_missions")


def public_modules() -> set[str]:
    """Every module of the packages whose name (and whose packages' names) has no leading underscore."""
    out = set()
    for package in PACKAGES:
        root = REPO / "ros2_ws" / "src" / package
        for path in (root / package).rglob("*.py"):
            parts = path.relative_to(root).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            if not any(part.startswith("_") for part in parts):
                out.add(".".join(parts))
    return out


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The site built from a copy of docs/ (the source tree is left as it is), with warnings as errors."""
    tmp = tmp_path_factory.mktemp("docs")
    shutil.copytree(DOCS, tmp / "docs", ignore=shutil.ignore_patterns("_build", "generated"))
    shutil.copy(REPO / "CHANGELOG.md", tmp / "CHANGELOG.md")
    env = dict(os.environ, INFANTE_DOCS_REPO=str(REPO))
    done = subprocess.run([sys.executable, "-m", "sphinx", "-b", "html", "-W", "--keep-going", "-q", "-j", "2",
                           str(tmp / "docs"), str(tmp / "html")], capture_output=True, text=True, env=env,
                          timeout=1200)
    return done, tmp


def test_the_site_builds_with_warnings_as_errors(built):
    done, _ = built
    assert done.returncode == 0, done.stderr[-4000:]


def test_every_public_module_is_in_the_api_reference(built):
    _, tmp = built
    documented = {p.stem for p in (tmp / "docs" / "generated").glob("*.rst")}
    missing = sorted(public_modules() - documented)
    assert not missing, missing
    html = {p.stem for p in (tmp / "html" / "generated").glob("*.html")}
    assert public_modules() <= html


def test_the_readme_is_short_and_its_links_resolve():
    text = (REPO / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 150
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    assert links, "the README links its pages"
    for link in links:
        if "://" not in link:
            assert (REPO / link).exists(), link
    for page in re.findall(r"\]\(docs/([\w/-]+)\.md\)", text):
        assert (DOCS / f"{page}.md").is_file(), page


def test_every_results_page_was_written_by_its_script():
    pages = [p for p in (DOCS / "results").glob("*.md") if p.name != "index.md"]
    assert pages, "no results page"
    for page in pages:
        second = page.read_text(encoding="utf-8").split("\n\n")[1]
        assert second.startswith("Written by the script on "), page.name
        assert re.search(r"Command: `scripts/\w+\.py[^`]*--docs[^`]*`", second), page.name
