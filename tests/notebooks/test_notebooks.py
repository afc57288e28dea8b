"""Every notebook runs top to bottom (they are written to be short by default), ends on a held
grasp, uses the registry's default method where it picks one, and keeps its file small."""

import re
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).parents[2] / "notebooks").glob("*.ipynb"))
MAX_LINES = 40  # printed lines per cell: a summary, not a dump (the pipeline's graph as DOT was ~100)
MAX_BYTES = 20_000  # a notebook as committed: its stored outputs cleared or small


def code_cells(notebook):
    return [cell for cell in notebook.cells if cell.cell_type == "code"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_runs(path):
    notebook = nbformat.read(path, as_version=4)
    resources = {"metadata": {"path": str(path.parent)}}
    NotebookClient(notebook, timeout=300, kernel_name="python3", resources=resources).execute()
    outputs = [o for cell in code_cells(notebook) for o in cell.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    for cell in code_cells(notebook):
        printed = "".join(o.get("text", "") for o in cell.get("outputs", []) if o.get("name") == "stdout")
        assert printed.count("\n") <= MAX_LINES, f"{path.name}: a cell printed {printed.count(chr(10))} lines"
    # It ends on the held grasp, drawn (the last cell asserts that one held, then shows it).
    last = code_cells(notebook)[-1]
    assert re.search(r"^assert (held|outcome\.success)\b", last.source, re.MULTILINE), last.source
    assert any("image/png" in o.get("data", {}) for o in last.get("outputs", [])), f"{path.name}: no figure at the end"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_a_notebook_picks_the_registrys_default_method(path):
    source = "\n".join(cell.source for cell in code_cells(nbformat.read(path, as_version=4)))
    assert not re.search(r"""['"](heuristic|palm-diffusion|tactile-refined|force-closure)['"]""", source)
    if re.search(r"\b(propose_grasps|grasp_own_object)\(", source):
        assert re.search(r"\b(propose_grasps|grasp_own_object)\(.*\bDEFAULT_METHOD\b", source)
    if "grasps_from_cloud(" in source:
        assert re.search(r"grasps_from_cloud\(DEFAULT_CLOUD_METHOD\b", source)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_a_notebook_is_stored_small(path):
    assert path.stat().st_size <= MAX_BYTES


def test_there_is_a_notebook():
    assert NOTEBOOKS
