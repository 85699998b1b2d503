"""The notebooks in notebooks/ run top to bottom and show their pictures; committed without outputs.

Each notebook is executed with nbclient (kernel ``python3`` of ipykernel, started with this
interpreter) in a temporary working folder, with ``DP3_NOTEBOOK_QUICK=1`` so that it picks small
benches and short time limits (the default of notebooks 01-03, whose first cell has
``FULL_STUDY = False``; the env var keeps a notebook quick even when someone set it to True), ``DP3_NOTEBOOK_CACHE`` pointing at one motion-table cache shared
by the four notebooks of this session (a bench's tables are built once), and ``TMPDIR`` in the
test's folder (the notebooks export to temporary folders). Cells tagged ``picture``
must output a PNG image, cells tagged ``animation`` an HTML animation with embedded frames.
"""
from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
NAMES = ("01_quickstart", "02_cp_vs_search", "03_online_execution", "04_real_drill_plan")
#: notebooks whose default run is the short one (FULL_STUDY = False) and that leave no temporary folder
SHORT_BY_DEFAULT = NAMES
TIMEOUT_S = 900  #: per cell; quick mode cells take seconds to a minute on a loaded 2-core box


def _read(name: str) -> nbformat.NotebookNode:
    return nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)


def test_the_four_notebooks_are_there_and_committed_without_outputs():
    assert sorted(p.stem for p in NOTEBOOKS.glob("*.ipynb")) == sorted(NAMES)
    for name in NAMES:
        nb = _read(name)
        nbformat.validate(nb)
        code = [c for c in nb.cells if c.cell_type == "code"]
        assert code, name
        for k, c in enumerate(code):
            assert c.outputs == [], f"{name}: code cell {k} carries outputs (strip them before committing)"
            assert c.execution_count is None, f"{name}: code cell {k} has an execution count"
        # the first code cell reads quick mode, and every notebook shows at least one picture
        assert "DP3_NOTEBOOK_QUICK" in code[0].source, name
        if name in SHORT_BY_DEFAULT:  # the long study behind one switch, off
            assert "\nFULL_STUDY = False\n" in code[0].source, name
        assert any("picture" in c.metadata.get("tags", []) for c in code), name


@pytest.fixture(scope="module")
def oracle_cache(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("oracle-cache")


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_notebook_runs_and_shows_its_pictures(name, tmp_path, oracle_cache, monkeypatch):
    monkeypatch.setenv("DP3_NOTEBOOK_QUICK", "1")
    monkeypatch.setenv("DP3_NOTEBOOK_CACHE", str(oracle_cache))
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # the notebooks' temporary folders (exports) land here
    nb = _read(name)
    client = NotebookClient(nb, timeout=TIMEOUT_S, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}})
    try:
        client.execute()  # raises CellExecutionError naming the cell (and its output) if any cell raises
    finally:  # the executed notebook, with its outputs, for a look after a failure
        nbformat.write(nb, tmp_path / f"{name}.executed.ipynb")
    pictures = 0
    for k, c in enumerate(c for c in nb.cells if c.cell_type == "code"):
        assert not [o for o in c.outputs if o.output_type == "error"], f"{name}: code cell {k} raised"
        tags = c.metadata.get("tags", [])
        data = [o.get("data", {}) for o in c.outputs if o.output_type in ("display_data", "execute_result")]
        if "picture" in tags:
            pngs = [d for d in data if d.get("image/png")]
            assert pngs, f"{name}: code cell {k} should show a picture:\n{c.source}"
            pictures += len(pngs)
        if "animation" in tags:
            html = "".join(d.get("text/html", "") for d in data)
            assert "data:image/png;base64" in html, f"{name}: code cell {k} should show an animation"
    assert pictures >= 1
    if name in SHORT_BY_DEFAULT:  # nothing left in the temporary folder but what this test wrote
        left = sorted(p.name for p in tmp_path.iterdir() if p.name != f"{name}.executed.ipynb")
        assert left == [], f"{name} left {left} behind"
