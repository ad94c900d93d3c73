"""The documentation's links to sections: every ``#…``, ``README.md#…`` and
``results/README.md#…`` link in the two READMEs names a heading that exists (GitHub's
anchors)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = {"README.md": ROOT / "README.md", "results/README.md": ROOT / "results" / "README.md"}


def _anchors(text: str) -> set[str]:
    """GitHub's anchors of the markdown headings in ``text``: lowercase, punctuation dropped
    (letters, digits, spaces, hyphens and underscores kept), spaces as hyphens, a repeated
    anchor numbered from -1."""
    seen: dict[str, int] = {}
    out = set()
    in_code = False
    for line in text.splitlines():
        if line.startswith("```"):
            in_code = not in_code
        if in_code or not re.match(r"#{1,6} ", line):
            continue
        title = line.lstrip("#").strip().lower()
        slug = re.sub(r"[^\w\- ]", "", title).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def test_section_links_name_existing_headings() -> None:
    anchors = {name: _anchors(path.read_text(encoding="utf-8")) for name, path in DOCS.items()}
    broken = []
    for name, path in DOCS.items():
        text = path.read_text(encoding="utf-8")
        for target, anchor in re.findall(r"\]\(((?:\.\./|results/)?README\.md)?#([^)\s]+)\)", text):
            if not target:
                doc = name
            elif name == "results/README.md":
                doc = "README.md" if target == "../README.md" else "results/README.md"
            else:
                doc = target
            if anchor not in anchors[doc]:
                broken.append(f"{name}: {doc}#{anchor}")
    assert not broken, broken


def test_the_anchor_rule_matches_github_on_known_headings() -> None:
    assert _anchors("## The clearance grid, A/B (`results/benchmark-clearance-ab.json`)") == {
        "the-clearance-grid-ab-resultsbenchmark-clearance-abjson"
    }
    assert _anchors("### Table 1: the 3 x 2 core (evaluation seed 1, complete)") == {
        "table-1-the-3-x-2-core-evaluation-seed-1-complete"
    }
    assert _anchors("# A\n## A") == {"a", "a-1"}
