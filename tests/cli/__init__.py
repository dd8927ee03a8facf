"""Tests of the command line; ``parse_cli`` is shared by its config tests."""

from __future__ import annotations

import copy

from quietsky.cli.parser import build_parser


def parse_cli(*argv):
    """The namespace of ``quietsky ARGV`` and a deep copy of its fields (to show a command's
    config leaves the namespace as it was)."""
    ns = build_parser().parse_args(list(argv))
    return ns, copy.deepcopy(vars(ns))
