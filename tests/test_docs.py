"""The documentation: every relative link resolves, the README stays short, the quick start stays.

Fast (reads text files only, no solves, no project imports). Checked: every relative link and
image in README.md and docs/**/*.md points to an existing file, and a ``#anchor`` to a heading
of the target Markdown file (GitHub's heading slugs). Links to http(s)/mailto and anything inside
code (fenced blocks and inline code spans) are ignored.
"""
import re
import sys
import unicodedata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
README_MAX_BYTES = 12_000          # "README <= 12 KB" (issue 11), measured like `wc -c`

FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,})")
INLINE_CODE = re.compile(r"(`+)(?:(?!\1).)+?\1")
# [text](target "title") and ![alt](target); the text may hold one level of brackets.
INLINE_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*(<[^>]*>|[^)\s]+)(?:\s+[\"'(][^)]*)?\)")
REFERENCE_DEF = re.compile(r"^ {0,3}\[[^\]]+\]:\s*(<[^>]*>|\S+)")
HEADING = re.compile(r"^ {0,3}(#{1,6})\s+(.*?)\s*#*\s*$")
EXTERNAL = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")   # http:, https:, mailto:, ...


def markdown_files():
    """README.md and every *.md under docs/ (sorted)."""
    return [README] + sorted((ROOT / "docs").rglob("*.md"))


def prose_lines(text, strip_code=True):
    """(line number, line) of the lines outside fenced code blocks, inline code removed."""
    fence = None
    for number, line in enumerate(text.splitlines(), start=1):
        match = FENCE.match(line)
        if fence is None and match:
            fence = match.group(1)[0] * len(match.group(1))
            continue
        if fence is not None:
            if line.strip().startswith(fence):
                fence = None
            continue
        yield number, INLINE_CODE.sub("", line) if strip_code else line


def links(text):
    """(line number, target) of every link and image outside code."""
    for number, line in prose_lines(text):
        targets = [m.group(1) for m in INLINE_LINK.finditer(line)]
        ref = REFERENCE_DEF.match(line)
        if ref:
            targets.append(ref.group(1))
        for target in targets:
            yield number, target.strip("<>")


def slug(heading):
    """GitHub's anchor of a heading: rendered text, lower case, punctuation dropped, '-' for ' '."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)    # a link shows its text
    text = re.sub(r"[`*~]|<[^>]+>", "", text)                         # code/emphasis marks, tags
    text = unicodedata.normalize("NFC", text).strip().lower()
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def anchors(path):
    """Every heading anchor of a Markdown file (duplicates numbered -1, -2, ... as GitHub does)."""
    seen, result = {}, set()
    for _, line in prose_lines(path.read_text(encoding="utf-8"), strip_code=False):
        match = HEADING.match(line)
        if not match:
            continue
        base = slug(match.group(2))
        n = seen.get(base, 0)
        seen[base] = n + 1
        result.add(base if n == 0 else f"{base}-{n}")
    return result


def broken_links(path):
    """Messages for the relative links of one Markdown file that do not resolve."""
    problems = []
    for number, target in links(path.read_text(encoding="utf-8")):
        if EXTERNAL.match(target) or target.startswith("//"):
            continue
        file_part, _, anchor = target.partition("#")
        dest = (path.parent / file_part).resolve() if file_part else path
        where = f"{path.relative_to(ROOT)}:{number}: ({target})"
        if not dest.exists():
            problems.append(f"{where} no such file {dest}")
        elif anchor and dest.suffix == ".md" and anchor.lower() not in anchors(dest):
            problems.append(f"{where} no heading #{anchor} in {dest.name}")
    return problems


def section(text, title):
    """The lines of the '## <title>' section of a Markdown text (up to the next heading <= ##)."""
    out, inside = [], False
    for line in text.splitlines():
        if re.match(r"^#{1,2}\s", line):
            inside = line.lstrip("#").strip().lower() == title.lower()
            continue
        if inside:
            out.append(line)
    return out


def test_markdown_files_found():
    names = {p.relative_to(ROOT).as_posix() for p in markdown_files()}
    assert "README.md" in names and "docs/benchmarks.md" in names


@pytest.mark.parametrize("path", markdown_files(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_resolve(path):
    problems = broken_links(path)
    assert not problems, "broken links:\n" + "\n".join(problems)


def test_readme_at_most_12_kb():
    size = len(README.read_bytes())
    assert size <= README_MAX_BYTES, f"README.md is {size} bytes (> {README_MAX_BYTES})"


def test_readme_quick_start_commands():
    lines = section(README.read_text(encoding="utf-8"), "Quick start")
    assert lines, "README.md has no '## Quick start' section"
    commands = [line.split("#")[0].strip() for line in lines]
    assert "make sweep" in commands, "the quick start lost `make sweep`"
    assert "make test" in commands, "the quick start lost `make test`"


def test_checker_catches_broken_links(tmp_path, monkeypatch):
    """The checker itself: a missing file, a missing anchor; code and external links ignored."""
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    (tmp_path / "other.md").write_text("# A title (`x.py`)\n\n## Twice\n\n## Twice\n", encoding="utf-8")
    (tmp_path / "pic.png").write_bytes(b"")
    page = tmp_path / "page.md"
    page.write_text(
        "# Page\n\n[ok](other.md) ![img](pic.png) [a](other.md#a-title-xpy) [d](other.md#twice-1)\n"
        "[self](#page) [web](https://example.org/nope.md) `[code](missing.md)`\n"
        "```\n[fenced](missing.md)\n```\n"
        "[bad](missing.md) [anchor](other.md#nope)\n[ref]: gone.md\n",
        encoding="utf-8")
    problems = broken_links(page)
    assert len(problems) == 3, problems
    assert any("missing.md" in p for p in problems)
    assert any("#nope" in p for p in problems)
    assert any("gone.md" in p for p in problems)
