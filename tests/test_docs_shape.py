"""The README a newcomer scans in a minute, and docs/methods.md's short sections: their shape,
measured on the files as committed."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def prose_blocks(text: str) -> list[tuple[int, list[str]]]:
    """(first line number, lines) of each paragraph or list item, outside code fences, headings
    and tables."""
    blocks, current, fenced = [], None, False
    for number, line in enumerate(text.splitlines(), 1):
        if line.startswith("```"):
            fenced, current = not fenced, None
            continue
        if fenced or not line.strip() or line.startswith(("#", "|")):
            current = None
            continue
        if current is None or re.match(r"\s*([*-]|\d+\.) ", line):  # a new item starts a block
            current = (number, [])
            blocks.append(current)
        current[1].append(line)
    return blocks


def test_blocks_are_split_at_blank_lines_list_items_and_fences():
    text = "a\nb\n\n* one\n  two\n* three\n```\nx\ny\n```\n| t |\n"
    assert [(n, len(lines)) for n, lines in prose_blocks(text)] == [(1, 2), (4, 2), (6, 1)]


def test_the_readme_is_short_and_no_paragraph_is_over_six_lines():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 160
    long = [n for n, lines in prose_blocks(text) if len(lines) > 6]
    assert not long, f"README.md paragraphs over 6 lines start at lines {long}"


def test_no_bullet_of_the_methods_page_is_over_120_words():
    text = (ROOT / "docs" / "methods.md").read_text()
    bullets = [(n, " ".join(lines)) for n, lines in prose_blocks(text)
               if re.match(r"\s*[*-] ", lines[0])]  # fmt: skip
    assert len(bullets) > 10
    long = [n for n, words in bullets if len(words.split()) > 120]
    assert not long, f"docs/methods.md bullets over 120 words start at lines {long}"


def anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower().replace("`", ""))
    return text.replace(" ", "-")


def test_anchors_follow_githubs_rule():
    assert anchor("The plateaued sweeps' step 1s") == "the-plateaued-sweeps-step-1s"
    assert anchor("When a claim fails: hypothesis first") == "when-a-claim-fails-hypothesis-first"
    assert anchor("Table II in the paper's regime") == "table-ii-in-the-papers-regime"


def test_every_link_into_a_page_of_the_docs_names_one_of_its_headings():
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    headings = {}
    for page in pages:
        lines = page.read_text().splitlines()
        headings[page.resolve()] = {anchor(h.lstrip("#")) for h in lines if h.startswith("#")}
    broken = []
    for page in pages:
        for target, name in re.findall(r"\]\(([\w./-]*\.md)?#([\w-]+)\)", page.read_text()):
            linked = (page.parent / target).resolve() if target else page.resolve()
            if linked in headings and name not in headings[linked]:
                broken.append(f"{page.name} -> {target or page.name}#{name}")
    assert not broken, broken
