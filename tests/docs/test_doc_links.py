"""Every relative link of README.md and of the Markdown pages under docs/ points at a file
that exists, and a link with an anchor at a heading of that page (GitHub's anchor rules)."""

from __future__ import annotations

from pathlib import Path

from doc_text import anchors, broken_links, doc_files, github_anchor, relative_links


def test_every_relative_link_and_anchor_resolves() -> None:
    files = doc_files()
    assert len(files) > 8
    assert sum(len(relative_links(f)) for f in files) > 30, "links were found"
    problems = [p for f in files for p in broken_links(f)]
    assert not problems, "broken links:\n" + "\n".join(problems)


def test_github_anchors() -> None:
    assert github_anchor("Quick start: the service") == "quick-start-the-service"
    assert github_anchor("Limits, caching, batching") == "limits-caching-batching"
    assert github_anchor("The `make bench` table (2026-12-22)") == "the-make-bench-table-2026-12-22"
    assert (
        github_anchor("Contract 3: the reasoner, over HTTP") == "contract-3-the-reasoner-over-http"
    )


def test_a_broken_link_or_anchor_is_reported(tmp_path: Path) -> None:
    (tmp_path / "other.md").write_text("# A heading\n\n## Twice\n\n## Twice\n")
    page = tmp_path / "page.md"
    page.write_text(
        "[ok](other.md#a-heading) [ok2](other.md#twice-1) [self](#here)\n"
        "# Here\n"
        "[gone](missing.md) [bad anchor](other.md#nope) ![img](pic.png)\n"
        "`[not a link](nowhere.md)` [web](https://example.com/x)\n"
        "```\n[in code](nowhere.md)\n```\n"
    )
    assert anchors(tmp_path / "other.md") == {"a-heading", "twice", "twice-1"}
    problems = broken_links(page)
    assert len(problems) == 3, problems
    assert "missing.md does not exist" in problems[0]
    assert "#nope" in problems[1]
    assert "pic.png does not exist" in problems[2]
