"""Every tutorial of ``examples/`` runs, cell by cell as in a notebook, and draws at least one figure.

The tutorials are Jupytext percent-format scripts. Their code cells run here in
one namespace, in order, without a kernel (matplotlib's Agg backend, the
working folder and the temporary folder inside pytest's); a cell that raises
fails the test with its number and its source.
"""

import tempfile
import traceback
from pathlib import Path

import jupytext
import matplotlib
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
TUTORIALS = sorted(EXAMPLES.glob("[0-9][0-9]_*.py"))


def test_there_are_the_four_tutorials():
    assert [path.stem for path in TUTORIALS] == ["01_audit_equations", "02_own_vehicle", "03_fly_and_compare",
                                                 "04_campaign"]


@pytest.mark.long
@pytest.mark.parametrize("path", TUTORIALS, ids=lambda path: path.stem)
def test_tutorial_runs(path, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # the tutorials' own temporary folders
    plt.close("all")
    cells = [cell for cell in jupytext.read(path).cells if cell.cell_type == "code"]
    namespace = {"__name__": "__main__"}
    for number, cell in enumerate(cells, 1):
        try:
            exec(compile(cell.source, f"{path.name}, code cell {number}", "exec"), namespace)
            continue
        except Exception:
            failure = traceback.format_exc()
        pytest.fail(f"{path.name}: code cell {number} of {len(cells)} failed:\n\n{cell.source}\n\n{failure}",
                    pytrace=False)
    figures = plt.get_fignums()
    plt.close("all")
    assert figures, f"{path.name} draws no figure"
