"""The example notebook runs from top to bottom, and the data types draw themselves."""

from pathlib import Path

import pytest

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "quickstart.ipynb"
#: Seconds one cell may take (a first render compiles the kernels).
CELL_TIMEOUT = 300


def test_the_example_notebook_runs(tmp_path):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbclient.NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.output_type == "error"]
    # the scene, the design and the comparison figure show as pictures, with one-line text
    pictures = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(pictures) >= 3
    texts = [o["data"]["text/plain"] for o in outputs if "text/plain" in o.get("data", {})]
    assert any(t.startswith("Scene('dome'") for t in texts)
    assert any(t.startswith("Design(claim1") for t in texts)
    assert all(len(t) < 400 for t in texts)
    assert (tmp_path / "dome-display.png").stat().st_size > 10_000
