"""The hiqarl command: a subcommand per job, each with its own --help; bad input in one line."""
import pytest

from launchers.cli import SUBCOMMANDS, main


def test_help_lists_every_subcommand(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert all(f"  {name} " in out for name in SUBCOMMANDS)
    assert main([]) == 2  # no command: the usage, and a failing exit


@pytest.mark.parametrize("name", sorted(SUBCOMMANDS))
def test_each_subcommand_has_its_own_help(name, capsys):
    with pytest.raises(SystemExit) as done:
        main([name, "--help"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: hiqarl {name}") and "--" in out.split("\n", 1)[1]


def test_unknown_command_and_bad_options_fail_in_one_line(capsys, tmp_path):
    assert main(["tabel"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown command 'tabel'" in err[0] and "table" in err[0]
    assert main(["train", "--method", "qarl", "--runs-dir", str(tmp_path)]) == 2
    assert "unknown method 'qarl'" in capsys.readouterr().err
