"""Every `hro-*` flag that README.md or a page under docs/ writes after the command's name
exists in that command's `--help` (for `hro-reasoner`: `hro-reasoner serve --help`), and every
`hro-*` command named there is a console script of the project."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from functools import cache
from pathlib import Path

import pytest
from doc_text import REPO, Mention, command_mentions, doc_files

BIN = Path(sys.executable).parent
PYPROJECTS = ("services/room_reasoner/pyproject.toml", "services/nav_agent/pyproject.toml")
HELP_ARGS = {"hro-reasoner": [["--help"], ["serve", "--help"]]}


def console_scripts() -> set[str]:
    scripts: set[str] = set()
    for name in PYPROJECTS:
        scripts |= set(tomllib.loads((REPO / name).read_text())["project"]["scripts"])
    return scripts


@cache
def help_text(command: str) -> str:
    texts = []
    for args in HELP_ARGS.get(command, [["--help"]]):
        done = subprocess.run(
            [str(BIN / command), *args], capture_output=True, text=True, timeout=120, check=True
        )
        texts.append(done.stdout)
    return "\n".join(texts)


def flag_problems(mentions: list[Mention]) -> list[str]:
    scripts = console_scripts()
    problems = []
    for mention in mentions:
        if mention.command not in scripts:
            problems.append(f"{mention.where}: {mention.command} is not a console script")
            continue
        text = help_text(mention.command)
        for flag in mention.flags:
            if not re.search(rf"(?<![\w-]){re.escape(flag)}(?![\w-])", text):
                problems.append(f"{mention.where}: {mention.command} has no flag {flag}")
    return problems


def test_every_documented_hro_flag_exists() -> None:
    mentions = [m for path in doc_files() for m in command_mentions(path)]
    assert len({m.command for m in mentions}) >= 4, "the docs name the four commands"
    assert sum(len(m.flags) for m in mentions) > 50, "flags were found in the docs"
    problems = flag_problems(mentions)
    assert not problems, "documented flags that do not exist:\n" + "\n".join(problems)


@pytest.mark.parametrize(
    ("text", "bad"),
    [
        ("Run `hro-eval --houses H --no-such-flag`.", "--no-such-flag"),
        ("```\nhro-reasoner serve --port 1 \\\n    --backendd packaged\n```", "--backendd"),
        ("```\nhro-compare --houses H\n   also: [--policies-x P]\n```", "--policies-x"),
        ("`hro-nope --help`", "hro-nope"),
    ],
)
def test_a_broken_flag_is_reported(tmp_path: Path, text: str, bad: str) -> None:
    page = tmp_path / "page.md"
    page.write_text(text + "\n")
    problems = flag_problems(command_mentions(page))
    assert problems and bad in problems[0]


def test_flags_after_a_shell_operator_are_not_the_commands(tmp_path: Path) -> None:
    page = tmp_path / "page.md"
    page.write_text("```\nhro-demo --out runs/x | tee log --color  # --comment-flag\n```\n")
    mentions = command_mentions(page)
    assert [m.flags for m in mentions] == [("--out",)]
