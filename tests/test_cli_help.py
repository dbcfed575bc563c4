"""The ``anavi`` help: every option and argument explained, no raw reStructuredText, no internals."""

import argparse

import pytest

from anavi.cli import main
from anavi.cli.parser import build_parser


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


def test_depth_files_png_millimetres_zero_is_no_hit(tmp_path):
    import numpy as np
    from PIL import Image

    from anavi.cli.predict import _read_depth

    mm = np.full((16, 64), 2500, np.uint16)
    mm[0, :4] = 0
    Image.fromarray(mm).save(tmp_path / "d.png")
    d = _read_depth(str(tmp_path / "d.png"))
    assert d[1, 1] == 2.5 and np.isinf(d[0, :4]).all()
    np.save(tmp_path / "s.npy", np.array([["a"]]))
    with pytest.raises(ValueError, match=r"s\.npy: depth must be numbers"):
        _read_depth(str(tmp_path / "s.npy"))
    with pytest.raises(FileNotFoundError, match="no such depth file"):
        _read_depth(str(tmp_path / "absent.npy"))


def test_predict_arguments_fail_before_a_model_loads(tmp_path, capsys):
    cases = [(["--grid", "g.png", "--grid-directions", "0"], "--grid-directions must be at least 1, got 0"),
             (["--direction", "1", "--distance", "-2"], "--distance must be >= 0 m, got -2"),
             (["--direction", "nan", "--distance", "2"], "--direction must be a finite number, got nan"),
             (["--direction", "1"], "give --direction DEG and --distance M, --grid PNG, or --sample-id ID")]
    for extra, message in cases:  # no params file, no checkpoint: the arguments alone are refused
        capsys.readouterr()
        assert main(["--params", str(tmp_path / "none.yaml"), "predict", "pano", *extra]) == 2
        assert capsys.readouterr().err.strip() == f"anavi predict: error: {message}"
