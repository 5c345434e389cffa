"""``flatscan`` itself: the command list, no command, ``python -m flatscan.cli``."""

from __future__ import annotations

import subprocess
import sys

import pytest

from flatscan.cli import COMMANDS, main


def test_help_lists_commands(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    for cmd in ("inspect", "flatten", "run", "validate", "compare", "sequence", "report"):
        assert cmd in out
    assert COMMANDS == ("inspect", "flatten", "run", "validate", "compare", "sequence", "report")


def test_no_command_prints_help_and_exits_2(capsys):
    assert main([]) == 2
    assert "COMMAND" in capsys.readouterr().out


def test_module_entry_point_reports_the_version():
    r = subprocess.run([sys.executable, "-m", "flatscan.cli", "--version"], capture_output=True, text=True,
                       check=False)
    from flatscan import __version__

    assert r.returncode == 0 and r.stdout.strip() == f"flatscan {__version__}"
