"""--help of davi-model, davi-simulate and davi-view: plain text, a default for every option, one --preset."""
from __future__ import annotations

import argparse

import pytest

from davi.control.cli import build_parser as simulate_parser
from davi.model.cli import build_parser as model_parser
from davi.viewer.cli import build_parser as view_parser


def parsers():
    """(name, parser) of every command and subcommand."""
    out = []
    for name, build in (("davi-model", model_parser), ("davi-simulate", simulate_parser), ("davi-view", view_parser)):
        top = build()
        out.append((name, top))
        for action in top._actions:
            if isinstance(action, argparse._SubParsersAction):
                out += [(f"{name} {sub}", p) for sub, p in action.choices.items()]
    return out


PARSERS = parsers()


@pytest.mark.parametrize("name, parser", PARSERS, ids=[n for n, _ in PARSERS])
def test_help_is_plain_text(name, parser):
    text = parser.format_help()
    assert "`" not in text and ":py:" not in text and "::" not in text, text


@pytest.mark.parametrize("name, parser", PARSERS, ids=[n for n, _ in PARSERS])
def test_every_option_names_its_default(name, parser):
    for action in parser._actions:
        if not action.option_strings or action.help in (None, argparse.SUPPRESS) or action.dest == "help":
            continue
        assert action.help and "default" in action.help, f"{name} {action.option_strings[0]}: {action.help!r}"
        if action.default not in (None, False) and not isinstance(action.default, bool):
            shown = f"{action.default:g}" if isinstance(action.default, float) else str(action.default)
            assert f"default: {shown}" in action.help, f"{name} {action.option_strings[0]}: {action.help!r}"


def test_preset_choices_are_the_same_everywhere():
    from davi.model.params import PRESETS
    seen = []
    for name, parser in PARSERS:
        for action in parser._actions:
            if "--preset" in action.option_strings:
                seen.append(name)
                assert tuple(action.choices) == tuple(PRESETS) and action.default == "default", name
                assert "(default: default)" in action.help, name
    assert len(seen) == 9   # modes, scene, equilibrium, study, tone, run, robustness, placement, davi-view
