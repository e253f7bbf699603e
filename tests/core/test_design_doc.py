"""docs/design.md's contract against the code: its commands, options, choices and public API exist.

The design file lists the options scripts rely on ("more may be added; these keep their
meaning"), so each documented flag must exist on its command and each documented choice
(``--model beckmann|ggx|...``) must be one the command accepts; the command list must be the
CLI's; every name of the "Public Python API" block must resolve.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import re
from pathlib import Path

import pytest

from urushi import cli

DESIGN = (Path(__file__).resolve().parents[2] / "docs" / "design.md").read_text(encoding="utf-8")
_FLAG = re.compile(r"(?<![\w-])(--?[A-Za-z][\w-]*)(?:\s+([\w.:-]+(?:\|[\w.:-]+)+))?")


def _options_block() -> dict[str, str]:
    """Command → its lines in the ``The options that scripts rely on`` code block."""
    block = DESIGN.split("The options that scripts rely on", 1)[1].split("```")[1]
    commands: dict[str, str] = {}
    name = ""
    for line in block.splitlines():
        if line.strip() and not line.startswith(" "):
            name = line.split()[0]
        if name:
            commands[name] = commands.get(name, "") + " " + line
    return commands


def _options(command: str) -> dict[str, argparse.Action]:
    """Every option string of a command, subcommands included, with its action."""
    parser = argparse.ArgumentParser()
    importlib.import_module(f"urushi.cli.{command.replace('-', '_')}").add_arguments(parser)
    found: dict[str, argparse.Action] = {}
    todo = [parser]
    while todo:
        for action in todo.pop()._actions:
            found.update({option: action for option in action.option_strings})
            if isinstance(action, argparse._SubParsersAction):
                todo += list(action.choices.values())
    return found


def test_the_command_list_is_the_clis() -> None:
    listed = re.search(r"Commands: (.*?)\.\n\n", DESIGN, re.S).group(1)
    assert re.findall(r"`([\w-]+)`", listed) == list(cli.COMMANDS)
    assert sorted(_options_block()) == sorted(set(cli.COMMANDS) - {"version", "doctor"})


@pytest.mark.parametrize("command", sorted(_options_block()))
def test_documented_options_and_choices_exist(command: str) -> None:
    options = _options(command)
    for flag, choices in _FLAG.findall(_options_block()[command]):
        assert flag in options, f"{command} {flag}"
        accepted = options[flag].choices
        if choices and accepted is not None:
            assert set(choices.split("|")) <= set(accepted), f"{command} {flag} {choices}"


def test_the_public_api_names_resolve() -> None:
    block = DESIGN.split("## Public Python API", 1)[1].split("```")[1]
    calls = re.findall(r"^(\w+)\.(\w+)", block, re.M)
    assert len(calls) >= 8
    core = importlib.import_module("urushi.core")
    for module, name in calls:
        assert hasattr(getattr(core, module), name), f"{module}.{name}"
    # keyword arguments the block shows (white=None, method="ols") are the functions' own
    for module, name, args in re.findall(r"^(\w+)\.(\w+)\(([^)]*)\)", block, re.M):
        params = inspect.signature(getattr(getattr(core, module), name)).parameters
        for keyword in re.findall(r"(\w+)=", args):
            assert keyword in params, f"{module}.{name}({keyword}=...)"


def test_the_checks_can_fail() -> None:
    assert "--no-such-flag" not in _options("roughness")
    assert "--pitch-um" in _options("roughness") and "--presets" in _options("library")
    assert not set("beckmann|lambert".split("|")) <= set(_options("fit-flat")["--model"].choices)
