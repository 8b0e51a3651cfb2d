"""Report notebooks run by papermill: the parameter arrives, an error in a cell still raises."""

import nbformat
import pytest
from papermill.exceptions import PapermillExecutionError

from uavuq_bayes.report import notebooks


def _notebook(directory, name, body):
    nb = nbformat.v4.new_notebook()
    params = nbformat.v4.new_code_cell('run_dir = "unset"')
    params.metadata["tags"] = ["parameters"]
    nb.cells = [params, nbformat.v4.new_code_cell(body)]
    nb.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3",
        "language": "python",
    }
    nbformat.write(nb, directory / f"{name}.ipynb")


def test_a_notebook_gets_its_run_dir_and_its_output_is_written(tmp_path):
    _notebook(tmp_path, "ok", "print('run_dir =', run_dir)")
    out = notebooks.execute("ok", tmp_path, tmp_path / "ok.out.ipynb", notebook_dir=tmp_path)
    text = "".join(
        o.get("text", "") for c in nbformat.read(out, 4).cells for o in c.get("outputs", [])
    )
    assert f"run_dir = {tmp_path.resolve()}" in text


def test_an_error_in_a_cell_raises_with_its_message_and_writes_nothing(tmp_path):
    """The kernel's own log is silenced (CRITICAL); the notebook's errors are not."""
    _notebook(tmp_path, "bad", "raise ValueError('no posterior in this run')")
    out = tmp_path / "bad.out.ipynb"
    with pytest.raises(PapermillExecutionError, match="no posterior in this run"):
        notebooks.execute("bad", tmp_path, out, notebook_dir=tmp_path)
    assert not out.exists()
