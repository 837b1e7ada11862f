"""The README and the documentation site: short front page, links that resolve, the API named.

``mkdocs build --strict`` (in ``.ci/run``) checks every link and reference of the
built site; these checks need no mkdocs and run in the fast tier.
"""

from __future__ import annotations

import re
from pathlib import Path

import redundancy

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")

#: A Markdown link or image: its target.
LINK = re.compile(r"\]\(([^)\s]+)\)")


def test_the_readme_is_a_front_page_of_at_most_250_lines():
    assert len(README.splitlines()) <= 250


def test_every_file_the_readme_links_exists_and_lies_in_the_site():
    targets = [t for t in LINK.findall(README) if not t.startswith(("http://", "https://"))]
    assert targets, "the README links into the docs"
    for target in targets:
        path = target.split("#")[0]
        assert path.startswith("docs/"), f"{target}: the site holds docs/ only"
        assert (ROOT / path).is_file(), f"the README links {target}, which does not exist"


def test_every_page_of_the_site_is_in_its_nav_and_every_nav_entry_exists():
    nav = re.findall(r":\s*([\w/]+\.md)\s*$", (ROOT / "mkdocs.yml").read_text(), re.M)
    pages = {str(p.relative_to(ROOT / "docs")) for p in (ROOT / "docs").rglob("*.md")}
    assert set(nav) == pages


def test_the_api_reference_documents_every_public_name():
    api = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    documented = set(re.findall(r"^::: redundancy\.(\w+)$", api, re.M))
    assert set(redundancy.__all__) <= documented
    assert {"load_robot", "make_law", "simulate", "Law"} <= documented
