"""The README and docs/: a front page of bounded size, and no relative link that points nowhere."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation but ``-``/``_`` dropped, spaces → ``-``."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    out, fence = set(), False
    for line in page.read_text().splitlines():
        if line.startswith("```"):
            fence = not fence
        elif not fence and (m := re.match(r"#+\s+(.*)", line)):
            out.add(_slug(m.group(1)))
    return out


def broken_links(pages: list[Path]) -> list[str]:
    """``page: target`` for every relative link (file or ``#anchor``) that does not resolve."""
    bad = []
    for page in pages:
        text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if re.match(r"[a-z]+://|mailto:", target):
                continue
            path, _, frag = target.partition("#")
            dest = (page.parent / path).resolve() if path else page
            if not dest.exists() or (frag and dest.suffix == ".md" and frag not in _anchors(dest)):
                bad.append(f"{page.name}: {target}")
    return bad


def test_readme_is_a_front_page():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 220


def test_every_relative_link_resolves():
    assert not broken_links(PAGES)


def test_the_link_check_finds_a_broken_link(tmp_path):
    page = tmp_path / "page.md"
    (tmp_path / "there.md").write_text("# A heading\n")
    page.write_text("[ok](there.md#a-heading) [gone](nowhere.md) [bad anchor](there.md#nope)\n")
    assert broken_links([page]) == ["page.md: nowhere.md", "page.md: there.md#nope"]
