"""Every notebook runs from a clean kernel at a small depth; a failing cell fails.

The depth is the notebooks' one parameter, ``UDOM_NOTEBOOK_DEPTH``; their
figures go to a temporary folder. The committed notebooks carry no outputs.
"""
import os
import pathlib

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOKS = sorted((pathlib.Path(__file__).parent.parent / "notebooks").glob("*.ipynb"))
DEPTH = os.environ.get("UDOM_TEST_NOTEBOOK_DEPTH", "7")


def test_there_is_a_notebook_per_part_of_the_paper():
    assert len(NOTEBOOKS) >= 8


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs(path, tmp_path, monkeypatch):
    nb = nbformat.read(path, as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), \
        "commit notebooks without outputs"
    # each opens with what the paper shows
    first = nb.cells[0]
    assert first.cell_type == "markdown" and first.source.startswith("# ")
    assert "paper" in first.source
    monkeypatch.setenv("UDOM_NOTEBOOK_DEPTH", DEPTH)
    monkeypatch.setenv("UDOM_FIGURE_DIR", str(tmp_path))
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    pngs = list(tmp_path.glob("*.png"))
    assert pngs and all(p.stat().st_size > 10_000 for p in pngs)
