"""Execute every notebook (jupytext .py files) on a tiny setting."""

import re
from pathlib import Path

import jupytext
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).parent.parent / "notebooks").glob("*.py"))


@pytest.mark.e2e
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs(path, tmp_path, monkeypatch):
    monkeypatch.setenv("AQUAJAX_NB_EPISODES", "20")
    monkeypatch.setenv("AQUAJAX_NB_SEEDS", "2")
    monkeypatch.setenv("AQUAJAX_NB_CAGES", "16")
    monkeypatch.setenv("AQUAJAX_NB_MPC_CAGES", "2")
    monkeypatch.setenv("AQUAJAX_NB_SCENARIOS", "none,all")
    monkeypatch.setenv("AQUAJAX_NB_BASELINES", "oracle,dp_fine,constant,mpc")
    monkeypatch.setenv("AQUAJAX_RESULTS", str(tmp_path / "results"))  # not the repository's results/
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # the kernel's temporary runs (notebook 03)
    notebook = jupytext.read(path)
    NotebookClient(notebook, timeout=600, kernel_name="python3",
                   resources={"metadata": {"path": str(path.parent)}}).execute()
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    assert any(o.get("output_type") == "display_data" for o in outputs)  # figures were drawn


def test_every_notebook_is_listed_with_how_to_run_it():
    """notebooks/README.md names each notebook (and no other) and the command that executes one."""
    readme = (NOTEBOOKS[0].parent / "README.md").read_text()
    listed = set(re.findall(r"^\| `(\w+)\.py` \|", readme, flags=re.M))
    assert listed == {p.stem for p in NOTEBOOKS} and len(listed) >= 5
    assert "jupytext --to ipynb --execute notebooks/" in readme
