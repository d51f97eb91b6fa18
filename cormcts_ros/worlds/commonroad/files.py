"""Reading and writing CommonRoad XML files (commonroad-io's XML reader and writer).

Only the XML format (2020a and later) is read: commonroad-io's protobuf reader needs
protobuf 3.20.2, which this environment does not hold (requirements-commonroad.txt), so
these functions import the XML classes directly, never ``CommonRoadFileReader``.
"""

from __future__ import annotations

import logging
from pathlib import Path

from commonroad.common.reader.file_reader_xml import XMLFileReader
from commonroad.common.writer.file_writer_interface import OverwriteExistingFile
from commonroad.common.writer.file_writer_xml import XMLFileWriter
from commonroad.planning.planning_problem import PlanningProblemSet
from commonroad.scenario.scenario import Location, Scenario, Tag

from cormcts_ros.planner.config import ConfigError

LOG = logging.getLogger(__name__)
XML_SUFFIX = ".xml"


def read_commonroad(path: str | Path) -> tuple[Scenario, PlanningProblemSet]:
    """The scenario and planning problems of a CommonRoad XML file (ConfigError if unreadable)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"commonroad: no such file {str(path)!r}")
    if path.suffix.lower() != XML_SUFFIX:
        raise ConfigError(f"commonroad: {path} is not an XML file (only XML is supported)")
    try:
        return XMLFileReader(str(path)).open()
    except Exception as exc:  # noqa: BLE001 - commonroad-io raises many error types
        raise ConfigError(f"commonroad: cannot read {path}: {type(exc).__name__}: {exc}") from exc


def write_commonroad(
    path: str | Path,
    scenario: Scenario,
    problems: PlanningProblemSet,
    tags: set[Tag] | None = None,
) -> Path:
    """Write a scenario and its planning problems as CommonRoad XML (overwriting)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = XMLFileWriter(
        scenario,
        problems,
        author=scenario.author or "cormcts_ros",
        affiliation=scenario.affiliation or "cormcts_ros",
        source=scenario.source or "cormcts_ros",
        tags=tags or set(),
        location=scenario.location or Location(),
    )
    writer.write_to_file(str(path), OverwriteExistingFile.ALWAYS)
    LOG.debug("wrote %s", path)
    return path


def scenario_files(path: str | Path) -> list[Path]:
    """The XML file itself, or the XML files of a directory (recursively, sorted)."""
    path = Path(path)
    if path.is_dir():
        files = sorted(p for p in path.rglob(f"*{XML_SUFFIX}") if p.is_file())
        if not files:
            raise ConfigError(f"commonroad: no {XML_SUFFIX} files under {path}")
        return files
    if path.is_file():
        return [path]
    raise ConfigError(f"commonroad: {str(path)!r} is neither a file nor a directory")
