"""The ``funcnets`` command's argument layer: a mistyped option is named, with the closest known one,
before any other complaint (argparse alone checks required options first); usage errors are one line
with status 2, as every user error of the command.

Oracle: the options each command's ``--help`` lists.
"""

import pytest

from funcnets.cli import build_parser, main

#: A mistyped option of each kind of command, the option meant, and a message the mistake must not get.
MISTYPED = [
    (["fit-surface", "points.csv", "--szie", "8x8"], "--szie", "--size", "required"),
    (["fit-surface", "points.csv", "--size=8x8", "--smothing=gcv"], "--smothing", "--smoothing", None),
    (["fit", "add.json", "train.csv", "--bsaes", "poly:2"], "--bsaes", "--bases", None),
    (["predict", "fitted.json", "data.csv", "--ouptut", "out.csv"], "--ouptut", "--output", None),
    (["draw", "associative", "--otuput", "x.png"], "--otuput", "--output", "required"),
    (["--dbug", "equations", "associative"], "--dbug", "--debug", None),
]


def run(argv, capsys):
    status = main(argv)
    captured = capsys.readouterr()
    return status, captured.err


@pytest.mark.parametrize("argv, typed, meant, not_said", MISTYPED, ids=[m[1] for m in MISTYPED])
def test_a_mistyped_option_is_named_with_the_closest_option(argv, typed, meant, not_said, capsys, tmp_path,
                                                             monkeypatch):
    monkeypatch.chdir(tmp_path)  # refused before any file is read: none of them exists
    status, err = run(argv, capsys)
    assert status == 2
    assert err.count("\n") == 1 and err.startswith("funcnets: error: "), err
    assert f"unknown option {typed}; did you mean {meant}?" in err
    assert not_said is None or not_said not in err
    command = [] if argv[0].startswith("-") else argv[:1]
    with pytest.raises(SystemExit):
        main([*command, "--help"])
    assert meant in capsys.readouterr().out  # the suggestion is an option of that command


def test_an_option_far_from_every_known_one_points_to_help(capsys):
    status, err = run(["equations", "associative", "--zzzzzz"], capsys)
    assert status == 2 and err == ("funcnets: error: equations: unknown option --zzzzzz "
                                   "(see funcnets equations --help)\n")


def test_other_usage_errors_are_one_line_too(capsys):
    status, err = run(["fit-surface", "points.csv"], capsys)
    assert status == 2 and err.count("\n") == 1
    assert "one of the arguments --size --select --tolerance is required" in err and "funcnets fit-surface --help" in err


def test_unique_prefixes_negative_numbers_and_values_are_not_unknown_options(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = build_parser().parse_args(["fit-surface", "p.csv", "--si", "4x4", "--smoothing", "-1"])
    assert (args.size, args.smoothing) == ("4x4", "-1")  # argparse's own abbreviation still works
    status, err = run(["fit-surface", "p.csv", "--size", "4x4", "--smoothing", "-1"], capsys)
    assert status == 2 and "--smoothing" in err and "unknown option" not in err  # its own refusal


def test_the_global_options_work_after_the_command_too(tmp_path, capsys):
    """``--debug`` after the command's arguments shows the traceback, as before the command."""
    import funcnets as fn

    missing = str(tmp_path / "missing.csv")
    for argv in (["--debug", "fit-surface", missing, "--size", "4x4"],
                 ["fit-surface", missing, "--size", "4x4", "--debug"]):
        with pytest.raises(fn.FileFormatError, match="missing.csv"):
            main(argv)
    assert main(["fit-surface", missing, "--size", "4x4"]) == 2
    assert capsys.readouterr().err.startswith("funcnets: error: Cannot read points")
