"""The command line's help: every option's default said once, and where the others are."""

from __future__ import annotations

import re

import pytest

from jumpopt.app.cli import build_parser

COMMANDS = ["statics", "solve", "baseline", "track", "mujoco", "design", "sweep", "compare"]


def _help(*argv) -> str:
    parser = build_parser()
    if not argv:
        return parser.format_help()
    sub = next(a for a in parser._actions if a.dest == "command")
    return sub.choices[argv[0]].format_help()


@pytest.mark.parametrize("command", COMMANDS)
def test_each_default_is_said_once(command):
    text = " ".join(_help(command).split())
    assert "(default: None)" not in text
    # an option's help never carries two defaults
    for chunk in re.split(r"\s(?=--[a-z])", text):
        assert chunk.count("(default") <= 1, chunk


def test_the_top_level_help_says_where_defaults_are():
    text = _help()
    assert "each command's own --help" in text and "config-reference" in text


def test_an_option_with_a_value_default_shows_it():
    assert "(default: 30.0)" in " ".join(_help("compare").split())
    assert "(default: fine)" in " ".join(_help("solve").split())
