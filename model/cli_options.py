"""Command-line options shared by davi-model and davi-simulate: one name, choice order, default and help."""
from __future__ import annotations

import argparse

from .params import PRESETS
from .results import COMPACT_RATE_HZ, STORES

PRESET_HELP = ("model preset: default (the full fuselage mesh) or coarse (a fast mesh with the same physics, "
               "for tests and trials) (default: default)")


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the plain-text description's line breaks and leaves room for the option names."""

    def __init__(self, prog):
        super().__init__(prog, max_help_position=32, width=100)


def parser(prog: str, doc: str) -> argparse.ArgumentParser:
    """Top-level parser: the first docstring line as description, the rest as epilog."""
    first, _, rest = doc.strip().partition("\n")
    return argparse.ArgumentParser(prog=prog, description=first, epilog=rest.strip("\n") or None,
                                   formatter_class=HelpFormatter)


def add_subparser(sub, name: str, helptext: str) -> argparse.ArgumentParser:
    return sub.add_parser(name, help=helptext, description=helptext, formatter_class=HelpFormatter)


def add_model_options(p: argparse.ArgumentParser) -> None:
    """--preset and --params."""
    p.add_argument("--preset", default="default", choices=PRESETS, help=PRESET_HELP)
    p.add_argument("--params", metavar="FILE",
                   help="TOML file overriding any key of the preset's data/*.toml (default: none)")


def add_store_option(p: argparse.ArgumentParser) -> None:
    """--store compact|full for every command that writes runs."""
    p.add_argument("--store", default="compact", choices=STORES,
                   help=f"result files: compact keeps every time history at {COMPACT_RATE_HZ:g} Hz in float32 "
                        "(2-2.5 MB per 10 s run, tables exact), full keeps every solver step "
                        "(about 14 MB at h = 1 ms) (default: compact)")
