"""Fleet files: the rigs on a bench and their models, for importing a mine's drill plan.

A fleet file is a JSON object with the ``rigs`` and ``models`` parts of a
``dp3-instance/1`` document (FORMATS.md), in the same grid as the drill plan
and the geofence (x = easting, y = northing, m; headings in degrees)::

    {"rigs": [{"id": "R1", "model": "pitviper-311",
               "start": {"x": 512310, "y": 7012390, "heading_deg": 90},
               "park":  {"x": 512310, "y": 7012390, "heading_deg": 270}}],
     "models": {"pitviper-311": {"format": "dp3-rig/1", "...": "..."}}}

``models`` is optional: a rig's model not given there is looked up as a file
``models/<name>.json`` beside the fleet file (or on the usual search path,
:func:`dp3_cp.instance.models_search_path`). Other keys are ignored, so an
instance file serves as a fleet file too. This module checks only the shape
of the two parts; their content is validated once, by
:func:`dp3_cp.instance.parse_instance`, when the importer assembles the
instance, and problems are reported against the fleet file with their key
paths (``fleet.json: rigs[0].start.x: expected a number, got "a"``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..validate import Reader, read_json


@dataclass(frozen=True)
class FleetDoc:
    """The raw ``rigs`` list and ``models`` object of a fleet file, and the file's path."""

    rigs: list[Any]
    models: dict[str, Any] = field(default_factory=dict)
    path: str = ""

    @property
    def file(self) -> str:
        """The file's name, as errors name it."""
        return Path(self.path).name if self.path else ""


def parse_fleet(doc: Any, file: str, path: str = "") -> FleetDoc:
    """The rigs and models parts of a parsed fleet document (shape checked, content not yet)."""
    r = Reader(file)
    top = r.object(doc, "(top level)")
    r.raise_if_problems()
    assert top is not None
    rigs = r.list(r.get(top, "rigs", ""), "rigs")
    models = r.object(r.get(top, "models", "", required=False), "models")
    if rigs is not None and not rigs:
        r.problem("rigs", "expected at least one rig")
    r.raise_if_problems()
    return FleetDoc(list(rigs or []), dict(models or {}), path)


def read_fleet(path: str | Path) -> FleetDoc:
    """Read a fleet file (see the module docstring)."""
    return parse_fleet(read_json(path), Path(path).name, str(path))
