"""The quietsky log: --quiet / --verbose on every command, third-party output captured."""

import argparse
import logging
import sys
import warnings

from quietsky.cli.parser import build_parser
from quietsky.logs import LOG, QUIET, VERBOSE, captured, configure, level_of, quiet


def _leaves(parser, path=()):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _leaves(sub, (*path, name))
    if "func" in parser._defaults:
        yield path, parser


def test_every_command_takes_quiet_and_verbose():
    leaves = list(_leaves(build_parser()))
    assert len(leaves) > 20
    for path, parser in leaves:
        opts = {o for a in parser._actions for o in a.option_strings}
        assert {"--quiet", "--verbose"} <= opts, path


def test_levels():
    assert level_of() == logging.INFO
    assert level_of(quiet=True) == QUIET
    assert level_of(verbose=True) == VERBOSE
    assert level_of(quiet=True, verbose=True) == VERBOSE


def test_captured_output_and_warnings_become_debug_records(capsys, tmp_path):
    log = tmp_path / "log.txt"
    with log.open("w") as fh:
        configure(VERBOSE, fh)
        with captured("lib"):
            print("Creating directory /tmp/x")
            print("to stderr", file=sys.stderr)
            warnings.warn("an RTree warning", stacklevel=1)
        configure()  # back to the default handler
    out = capsys.readouterr()
    assert out.out == "" and out.err == ""  # nothing reached the terminal
    text = log.read_text()
    assert "DEBUG quietsky: lib: Creating directory /tmp/x" in text
    assert "lib: to stderr" in text
    assert "lib: UserWarning: an RTree warning" in text


def test_quiet_hides_notes_but_not_warnings(tmp_path):
    log = tmp_path / "log.txt"
    with log.open("w") as fh:
        configure(QUIET, fh)
        assert quiet()
        LOG.info("a note")
        LOG.warning("a warning")
        configure()
    assert log.read_text() == "warning: a warning\n"
    assert not quiet()
