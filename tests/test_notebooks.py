"""Every notebook in notebooks/ runs top to bottom (nbclient), is committed without outputs, and is listed."""

from __future__ import annotations

import re
from pathlib import Path

import nbformat
import pytest

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
PATHS = sorted(NOTEBOOKS.glob("*.ipynb"))
CELL_TIMEOUT = 300  # [s] per cell: each notebook takes a few seconds; this only stops a hang


def test_there_are_notebooks():
    """notebooks/ holds 01, 02, 03 ... without gaps."""
    assert [p.name[:2] for p in PATHS] == [f"{i:02d}" for i in range(1, len(PATHS) + 1)] and len(PATHS) >= 3


@pytest.mark.slow
@pytest.mark.parametrize("path", PATHS, ids=[p.stem for p in PATHS])
def test_notebook_runs(path, tmp_path):
    """Executes every cell in a fresh kernel, working directory a tmp dir (files land there, not in the
    repo); a cell that raises fails the test with the cell's error."""
    from nbclient import NotebookClient

    book = nbformat.read(path, as_version=4)
    client = NotebookClient(book, timeout=CELL_TIMEOUT, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    errors = [o for c in book.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert errors == []


@pytest.mark.parametrize("path", PATHS, ids=[p.stem for p in PATHS])
def test_notebook_is_stripped_and_says_what_it_shows(path):
    """Committed without outputs; the first cell is a markdown title with a 'What this shows' paragraph."""
    book = nbformat.read(path, as_version=4)
    for cell in book.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, f"{path.name} has outputs: strip them"
    first = book.cells[0]
    assert first.cell_type == "markdown" and first.source.startswith("# ") and "What this shows" in first.source


def test_readme_lists_every_notebook():
    readme = (NOTEBOOKS / "README.md").read_text()
    listed = set(re.findall(r"\[?`?(\d\d_[a-z_]+\.ipynb)", readme))
    assert listed == {p.name for p in PATHS}
