"""``cormcts <verb>``: one command for every tool."""

from __future__ import annotations

import json
from pathlib import Path

from cormcts_ros.tools.cli import VERBS, main


def test_without_a_verb_it_lists_the_verbs(capsys) -> None:
    assert main([]) == 2
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    assert all(verb in text for verb in VERBS)


def test_an_unknown_verb_is_refused(capsys) -> None:
    assert main(["frobnicate"]) == 2
    assert "unknown verb 'frobnicate'" in capsys.readouterr().err


def test_a_verb_runs_its_tool(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert (
        main(
            [
                "eval",
                "--scenarios",
                "exit",
                "--planners",
                "cor_mp",
                "--nominal",
                "--jobs",
                "1",
                "--quiet",
                "--no-plots",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    (row,) = json.loads((out / "results.json").read_text())
    assert row["scenario"] == "exit" and row["planner"] == "cor_mp" and row["nominal"] is True


def test_every_verb_names_an_existing_entry_point() -> None:
    import importlib

    for module, function, _ in VERBS.values():
        assert callable(getattr(importlib.import_module(module), function)), (module, function)
