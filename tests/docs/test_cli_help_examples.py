"""`--help` of hro-reasoner, hro-eval, hro-compare and hro-demo ends with one worked example,
whose command line the real parser accepts and whose input paths exist."""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from doc_text import REPO

from nav_agent.eval.cli_args import compare_parser, eval_parser
from nav_agent.eval.demo import build_parser as demo_parser
from room_reasoner.launch.cli import build_parser as reasoner_parser

BIN = Path(sys.executable).parent
PARSERS: dict[str, Callable[[], argparse.ArgumentParser]] = {
    "hro-reasoner": reasoner_parser,
    "hro-eval": eval_parser,
    "hro-compare": compare_parser,
    "hro-demo": demo_parser,
}


def exact_parser(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The parser (and its subparsers) without prefix matching: an example must spell its flags
    in full, as a reader copies them."""
    parser.allow_abbrev = False
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                exact_parser(sub)
    return parser


def example_command(help_text: str, command: str) -> list[str]:
    """The example's command line: the last paragraph must start with "example:" and hold one
    line that runs `command` (backslash continuations joined)."""
    last = help_text.strip().split("\n\n")[-1]
    assert last.startswith("example:"), f"{command} --help does not end with an example"
    lines = last.replace("\\\n", " ").split("\n")[1:]
    runs = [line.strip() for line in lines if line.strip().startswith(command + " ")]
    assert len(runs) == 1, f"{command}: one example command line, found {runs}"
    return shlex.split(runs[0])


@pytest.mark.parametrize("command", sorted(PARSERS))
def test_help_ends_with_a_worked_example(command: str) -> None:
    done = subprocess.run(
        [str(BIN / command), "--help"], capture_output=True, text=True, timeout=120, check=True
    )
    argv = example_command(done.stdout, command)
    args = exact_parser(PARSERS[command]()).parse_args(argv[1:])  # exits (SystemExit) on a bad flag
    for name, value in vars(args).items():
        for path in value if isinstance(value, list) else [value]:
            if isinstance(path, Path) and name != "out":  # inputs only; --out is created
                assert (REPO / path).exists(), f"{command} example: {path} does not exist"


def test_an_example_with_a_wrong_flag_fails() -> None:
    for flag in ("--no-such-flag", "--episodes-per-hous"):  # unknown; a prefix of a real one
        text = f"usage: x\n\nexample: run it\n  hro-eval --houses h {flag} 1 --out o\n"
        argv = example_command(text, "hro-eval")
        with pytest.raises(SystemExit):
            exact_parser(eval_parser()).parse_args(argv[1:])
    with pytest.raises(AssertionError):
        example_command("usage: x\n\n  options only\n", "hro-eval")
