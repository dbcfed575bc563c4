"""The ``anavi`` help: every option and argument explained, no raw reStructuredText, no internals."""

import argparse

import pytest

from anavi.cli import build_parser, main


def parsers(p: argparse.ArgumentParser, name: str = "anavi"):
    yield name, p
    for action in p._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub, sp in action.choices.items():
                yield from parsers(sp, f"{name} {sub}")


def test_every_option_and_argument_has_help():
    missing = [f"{name}: {'/'.join(a.option_strings) or a.dest}" for name, p in parsers(build_parser())
               for a in p._actions
               if not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction)) and not a.help]
    assert not missing, missing


def test_every_subcommand_has_help():
    for action in build_parser()._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            assert set(helps) == set(action.choices) and all(helps.values()), helps


@pytest.mark.parametrize("argv", [["--help"], ["predict", "--help"], ["views", "export", "--help"]])
def test_help_text_is_plain(argv, capsys):
    with pytest.raises(SystemExit) as done:
        main(argv)
    assert done.value.code == 0
    out = capsys.readouterr().out
    assert "``" not in out and "(argument parsing only)" not in out and "`dvc" not in out
    assert out.startswith("usage: anavi")


def test_top_level_help_names_the_extra_commands(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    for word in ("predict", "views export", "scenes import", "plan --scene", "exit status 2"):
        assert word in out, word
