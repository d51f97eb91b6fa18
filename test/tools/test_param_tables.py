"""docs/ros_interface.md lists every declared parameter exactly as the code declares it."""

from __future__ import annotations

import pytest

from cormcts_ros.tools.param_tables import groups, markdown_row
from support.paths import REPO_ROOT

DOC = REPO_ROOT / "docs" / "ros_interface.md"


@pytest.mark.parametrize("group, specs", groups(), ids=[name for name, _ in groups()])
def test_every_parameter_is_documented_with_its_current_default(group: str, specs) -> None:
    text = DOC.read_text(encoding="utf-8")
    stale = [spec.name for spec in specs if markdown_row(spec) not in text]
    assert not stale, (
        f"{group} parameters missing or stale in {DOC.name}: {stale}; "
        "regenerate with `python -m cormcts_ros.tools.param_tables --write docs/ros_interface.md`"
    )
