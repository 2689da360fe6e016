"""The command line explains itself: every subcommand and option has help text, with its
default where it has one; `run --help` lists the scenes; `solve --kind` reads a file whose
kind the header cannot tell; a file cut off in its header is called truncated."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from lcpfric import cli
from lcpfric.scenes import SCENES

DATA = Path(__file__).resolve().parent / "data" / "siconos"


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_every_subcommand_and_option_has_help_with_its_default():
    parser = cli._parser()
    subs = _subparsers(parser)
    assert set(subs) == {"backends", "solve", "run", "study"}
    choice_help = {a.dest: a.help for a in next(
        a for a in parser._actions if isinstance(a, argparse._SubParsersAction))._choices_actions}
    missing = [name for name in subs if not choice_help.get(name)]
    assert not missing, f"subcommands without help: {missing}"
    for name, sub in subs.items():
        assert sub.description, f"`lcpfric {name} --help` has no description"
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            label = f"lcpfric {name} {'/'.join(action.option_strings) or action.dest}"
            assert action.help, f"{label}: no help text"
            if action.option_strings:  # an option says what happens when it is not given
                assert "default" in action.help, f"{label}: its help names no default"


def test_top_level_help_names_every_command(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for name in ("backends", "solve", "run", "study"):
        assert name in out
    assert not out.rstrip().endswith(",")


def test_run_help_lists_the_scenes(capsys):
    with pytest.raises(SystemExit):
        cli.main(["run", "--help"])
    out = capsys.readouterr().out
    for name, (_, _, summary) in SCENES.items():
        assert name in out and summary in out


def test_solve_passes_the_kind_to_the_reader(capsys):
    """``--kind`` reaches the reader: an LCP file read as what it is solves; read as a 2D
    friction problem it is refused by the fc2d reader (its first number, n = 9, is not the
    dimension 2), which it would not be if the option were ignored."""
    f = DATA / "lcp" / "lcp_trivial.dat"
    assert cli.main(["solve", str(f), "--kind", "lcp"]) == 0
    assert "found=True" in capsys.readouterr().out
    assert cli.main(["solve", str(f), "--kind", "fc2d"]) == 2
    assert "dimension" in capsys.readouterr().err


def test_a_file_cut_off_in_its_header_is_called_truncated(tmp_path, capsys):
    f = tmp_path / "cut.dat"
    f.write_text("2 0\n")
    assert cli.main(["solve", str(f)]) == 2
    err = capsys.readouterr().err
    assert "truncated" in err and "header" in err and str(f) in err
