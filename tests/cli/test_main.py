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


@pytest.mark.parametrize("preset, expect", [(None, "False 0"), ("1", "True 1")])
def test_the_command_turns_numpys_huge_page_hint_off_unless_the_user_chose(preset, expect):
    import os

    code = ("import os\n"
            "from numpy._core.multiarray import _set_madvise_hugepage as hint\n"
            "from flatscan.cli import main\n"
            "main([])\n"
            "print(hint(False), os.environ['NUMPY_MADVISE_HUGEPAGE'])\n")
    env = {k: v for k, v in os.environ.items() if k != "NUMPY_MADVISE_HUGEPAGE"}
    if preset is not None:
        env["NUMPY_MADVISE_HUGEPAGE"] = preset
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert res.stdout.strip().splitlines()[-1] == expect
