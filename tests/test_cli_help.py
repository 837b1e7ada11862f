"""The help texts say what the commands do: ``view``'s default laws, once, the same everywhere."""

from __future__ import annotations

import re

import pytest

from redundancy.cli.main import main
from redundancy.cli.view import DEFAULT_VIEW_LAWS


def help_text(capsys, command: str) -> str:
    with pytest.raises(SystemExit) as done:
        main([command, "--help"])
    assert done.value.code == 0
    return " ".join(capsys.readouterr().out.split())  # argparse's line wrapping undone


def test_view_help_gives_one_default_for_the_laws_and_view_runs_those(capsys, tmp_path):
    text = help_text(capsys, "view")
    assert "default: all" not in text
    assert f"Default laws: {DEFAULT_VIEW_LAWS}." in text
    laws_help = re.search(r"--laws LIST comma-separated laws \(default: ([^;]+);", text)
    assert laws_help and laws_help.group(1) == DEFAULT_VIEW_LAWS
    page = tmp_path / "v.html"
    line = ["--q0=-30,90,60", "--deg", "--goal=0.6,1.0", "--no-progress"]
    assert main(["view", *line, "--html", str(page)]) == 0
    out = capsys.readouterr().out
    assert f"page written to {page} (custom: {DEFAULT_VIEW_LAWS.replace(',', ', ')})" in out


def test_compare_help_defaults_to_every_law_that_keeps_no_limits(capsys):
    from redundancy.laws import limitless_laws

    text = " ".join(help_text(capsys, "compare").split())
    assert f"(default: every law that keeps no limits: {', '.join(limitless_laws())};" in text
    assert "qp_torque_min" in text
