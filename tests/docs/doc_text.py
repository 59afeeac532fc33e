"""Reading the project's Markdown documentation for the documentation tests: fenced code
blocks with their info strings, the `hro-*` command lines and their flags, relative links and
the anchors GitHub derives from headings."""

from __future__ import annotations

import re
import shlex
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
README = REPO / "README.md"
DOCS = REPO / "docs"

FENCE = re.compile(r"^(`{3,})([^\n`]*)\n(.*?)^\1[ \t]*$", re.MULTILINE | re.DOTALL)
INLINE_CODE = re.compile(r"`[^`\n]+`")
# [text](target) and ![alt](target); the target ends at whitespace or the closing parenthesis.
LINK = re.compile(r"!?\[[^\]\n]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
HEADING = re.compile(r"^(#{1,6})[ \t]+(.+?)[ \t]*#*[ \t]*$", re.MULTILINE)
HTML_ANCHOR = re.compile(r"<a\s+(?:id|name)=\"([^\"]+)\"", re.IGNORECASE)
# An hro-* command mentioned in text: not part of a longer name or a path (".hro-installed").
# Policy names that look like commands (nav_agent.config.PolicyName) are not commands.
COMMAND = re.compile(r"(?<![\w./-])hro-(?!rooms\b)([a-z]+)\b")
FLAG = re.compile(r"(?<![\w-])(--[a-z][a-z0-9-]*)")
# Where a command's own arguments end on a line: a shell operator or a comment.
COMMAND_END = re.compile(r"\s(?:\||;|&&|#)\s|\)\s*$")


@dataclass(frozen=True)
class Block:
    """A fenced code block: its info string split into words, and its text."""

    info: tuple[str, ...]
    text: str
    line: int  # 1-based line of the opening fence

    @property
    def language(self) -> str:
        return self.info[0] if self.info else ""


def shown(path: Path) -> str:
    """The path relative to the repository where it lies inside it."""
    return str(path.relative_to(REPO)) if path.is_relative_to(REPO) else str(path)


def doc_files() -> list[Path]:
    """README.md and every Markdown file under docs/."""
    return [README, *sorted(DOCS.rglob("*.md"))]


def fenced_blocks(text: str) -> list[Block]:
    return [
        Block(tuple(m.group(2).split()), m.group(3), text.count("\n", 0, m.start()) + 1)
        for m in FENCE.finditer(text)
    ]


def prose(text: str) -> str:
    """The text without its fenced blocks (same line numbers: blocks become blank lines)."""
    return FENCE.sub(lambda m: "\n" * m.group(0).count("\n"), text)


@dataclass(frozen=True)
class Mention:
    """One `hro-*` command in the docs and the flags written after it."""

    command: str  # e.g. "hro-eval"
    flags: tuple[str, ...]
    where: str  # file:line


def _command_mentions(segment: str, where: str) -> list[Mention]:
    found = list(COMMAND.finditer(segment))
    mentions = []
    for i, match in enumerate(found):
        end = found[i + 1].start() if i + 1 < len(found) else len(segment)
        rest = segment[match.end() : end]
        stop = COMMAND_END.search(rest)
        if stop:
            rest = rest[: stop.start()]
        flags = tuple(dict.fromkeys(FLAG.findall(rest)))
        mentions.append(Mention(f"hro-{match.group(1)}", flags, where))
    return mentions


def _block_commands(block: Block) -> list[tuple[str, int]]:
    """Command lines of a code block: backslash continuations and indented lines that follow
    a line are joined to it (the usage blocks of the guides indent their option lines)."""
    commands: list[tuple[str, int]] = []
    for offset, line in enumerate(block.text.split("\n")):
        continued = commands and (commands[-1][0].endswith("\\") or line[:1] in (" ", "\t"))
        if continued and line.strip():
            text, start = commands[-1]
            commands[-1] = (text.rstrip("\\") + " " + line.strip(), start)
        else:
            commands.append((line, block.line + 1 + offset))
    return commands


def command_mentions(path: Path) -> list[Mention]:
    """Every `hro-*` command of a Markdown file: in code blocks and in inline code spans."""
    text = path.read_text()
    name = shown(path)
    mentions: list[Mention] = []
    for block in fenced_blocks(text):
        for line, number in _block_commands(block):
            mentions += _command_mentions(line, f"{name}:{number}")
    for number, line in enumerate(prose(text).split("\n"), start=1):
        for span in INLINE_CODE.findall(line):
            mentions += _command_mentions(span.strip("`"), f"{name}:{number}")
    return mentions


def github_anchor(heading: str) -> str:
    """The id GitHub gives a heading: lower case, markup and punctuation removed, spaces to
    hyphens (duplicates get -1, -2, ... from `anchors`)."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link's text only
    text = text.replace("`", "").strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    text = path.read_text()
    seen: dict[str, int] = {}
    result = set(HTML_ANCHOR.findall(text))
    for match in HEADING.finditer(prose(text)):
        base = github_anchor(match.group(2))
        count = seen.get(base, 0)
        seen[base] = count + 1
        result.add(base if count == 0 else f"{base}-{count}")
    return result


def relative_links(path: Path) -> list[tuple[str, int]]:
    """(target, line) of every link that is not a URL with a scheme, outside code."""
    links = []
    for number, line in enumerate(prose(path.read_text()).split("\n"), start=1):
        for target in LINK.findall(INLINE_CODE.sub("", line)):
            if not re.match(r"^[a-z][a-z0-9+.-]*:", target):
                links.append((target, number))
    return links


def broken_links(path: Path) -> list[str]:
    """Problems with the relative links of `path`: a missing file or a missing anchor."""
    problems = []
    for target, number in relative_links(path):
        file_part, _, anchor = target.partition("#")
        dest = (path.parent / file_part).resolve() if file_part else path
        where = f"{shown(path)}:{number}: {target}"
        if not dest.exists():
            problems.append(f"{where}: {file_part} does not exist")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            problems.append(f"{where}: no heading with anchor #{anchor} in {dest.name}")
    return problems


def curl_request(command: str) -> tuple[str, str, dict[str, str], str | None]:
    """(method, url, headers, body) of a `curl` command line as the README writes it."""
    words = shlex.split(command)
    if not words or words[0] != "curl":
        raise ValueError(f"not a curl command: {command!r}")
    method, url, headers, body = "GET", "", {}, None
    i = 1
    while i < len(words):
        word = words[i]
        if word in ("-d", "--data", "--data-raw"):
            body, method, i = words[i + 1], "POST", i + 1
        elif word in ("-H", "--header"):
            key, _, value = words[i + 1].partition(":")
            headers[key.strip()] = value.strip()
            i += 1
        elif word in ("-X", "--request"):
            method, i = words[i + 1], i + 1
        elif word in ("-s", "--silent", "-S", "-f", "--fail"):
            pass
        elif word.startswith("http"):
            url = word
        else:
            raise ValueError(f"curl option {word!r} is not understood by the docs test")
        i += 1
    if not url:
        raise ValueError(f"no URL in {command!r}")
    return method, url, headers, body
