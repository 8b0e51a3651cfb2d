"""Notebook reports: execute the parameterised notebooks on a run directory, gather one HTML.

Each notebook in ``notebooks/`` takes one papermill parameter, ``run_dir``, and reads the
artefacts it reports on from there (posteriors, forecasts, detection tables). A notebook is
executed only when the artefacts it needs exist, so a partial run still gets a report of what
it has. The executed notebooks are kept under ``RUN_DIR/notebooks/`` and concatenated behind a
generated first section — the diagnostics gate verdict and what the run holds — into one
self-contained ``RUN_DIR/report.html`` (figures embedded as data URIs; code cells hidden).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import nbformat

from uavuq_bayes import io
from uavuq_bayes.errors import InputError

NOTEBOOK_DIR = Path(__file__).resolve().parents[3] / "notebooks"
REPORT_NAME = "report.html"
GATE_NAME = "gate.json"


@dataclass(frozen=True)
class ReportNotebook:
    """A report notebook and the run artefacts (relative paths, any of) it needs."""

    name: str
    title: str
    needs: tuple[str, ...]


NOTEBOOKS = (
    ReportNotebook("calibration", "Calibration", ("battery_posterior.nc", "motor_posterior.nc")),
    ReportNotebook("forecast", "End-of-discharge forecast", ("forecast.nc",)),
    ReportNotebook("diagnosis", "Fault diagnosis", ("assessment/detection.csv",)),
)


def notebook_source(name: str, notebook_dir: Path = NOTEBOOK_DIR) -> Path:
    path = notebook_dir / f"{name}.ipynb"
    if not path.is_file():
        raise InputError(f"{path}: report notebook not found")
    return path


def applicable(run_dir: Path) -> list[ReportNotebook]:
    """The report notebooks whose artefacts exist in ``run_dir``."""
    return [nb for nb in NOTEBOOKS if any((run_dir / need).exists() for need in nb.needs)]


def execute(
    name: str,
    run_dir: Path,
    out_path: Path,
    *,
    notebook_dir: Path = NOTEBOOK_DIR,
    timeout: int = 900,
) -> Path:
    """Execute notebook ``name`` with ``run_dir`` as its parameter, writing ``out_path``."""
    import papermill

    source = notebook_source(name, notebook_dir)
    with io.atomic_path(out_path, force=True) as tmp:
        papermill.execute_notebook(
            str(source),
            str(tmp),
            parameters={"run_dir": str(run_dir.resolve())},
            kernel_name="python3",
            cwd=str(run_dir),
            progress_bar=False,
            execution_timeout=timeout,
            # The kernel's own log (a warning that it talks over local TCP, and at shutdown an
            # "ERROR | KeyboardInterrupt caught in kernel") said nothing about the notebook;
            # errors in the notebook still raise, with their traceback.
            extra_arguments=["--IPKernelApp.log_level=CRITICAL"],
        )
    return out_path


def read_gates(run_dir: Path) -> dict:
    """``gate.json`` of the run: ``{fit id: {"passed": bool, "failures": [...]}}``."""
    path = run_dir / GATE_NAME
    if not path.is_file():
        return {}
    return json.loads(path.read_text())


def _front_matter(run_dir: Path, executed: list[ReportNotebook]) -> nbformat.NotebookNode:
    gates = read_gates(run_dir)
    if not gates:
        verdict = "**Diagnostics gate: not run** (this run has no NUTS calibration)."
    elif all(g["passed"] for g in gates.values()):
        verdict = (
            '## <span style="color:#1a7f37">Diagnostics gate PASSED</span>\n'
            "R-hat ≤ 1.01, bulk and tail ESS ≥ 400 and no divergences, for every calibration."
        )
    else:
        verdict = (
            '## <span style="color:#cf222e">Diagnostics gate FAILED</span>\n'
            "Do not trust these posteriors before reading the failures below."
        )
    rows = ["| calibration | gate | failures |", "|---|---|---|"]
    for fit_id, gate in gates.items():
        failures = "; ".join(f"{f['variable']}: {f['reason']}" for f in gate["failures"]) or "none"
        rows.append(f"| {fit_id} | {'passed' if gate['passed'] else 'FAILED'} | {failures} |")
    manifest = run_dir / "manifest.json"
    steps = ""
    if manifest.is_file():
        record = json.loads(manifest.read_text())
        steps = "\n".join(
            f"- `{s['id']}` ({s['step']}): {s['wall_s']:.1f} s" for s in record.get("steps", [])
        )
    sections = "\n".join(f"- {nb.title}" for nb in executed)
    text = (
        f"# uavuq_bayes report — `{run_dir.name}`\n\n{verdict}\n\n"
        + ("\n".join(rows) + "\n\n" if gates else "")
        + (f"### Steps\n{steps}\n\n" if steps else "")
        + f"### Sections\n{sections}\n"
    )
    return nbformat.v4.new_markdown_cell(text)


def build_report(
    run_dir: str | Path,
    *,
    notebook_dir: Path = NOTEBOOK_DIR,
    log: Callable[[str], None] = lambda message: None,
) -> Path:
    """Execute the applicable notebooks on ``run_dir`` and write ``run_dir/report.html``."""
    from nbconvert import HTMLExporter

    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise InputError(f"{run_dir}: run directory not found")
    todo = applicable(run_dir)
    if not todo:
        raise InputError(
            f"{run_dir}: nothing to report (no posterior, forecast or assessment found)"
        )
    merged = nbformat.v4.new_notebook()
    merged.cells.append(_front_matter(run_dir, todo))
    for nb in todo:
        log(f"executing notebook {nb.name}")
        executed = execute(
            nb.name, run_dir, run_dir / "notebooks" / f"{nb.name}.ipynb", notebook_dir=notebook_dir
        )
        merged.cells.extend(nbformat.read(executed, as_version=4).cells)
    merged.metadata["title"] = f"uavuq_bayes report — {run_dir.name}"
    exporter = HTMLExporter(
        exclude_input=True, exclude_input_prompt=True, exclude_output_prompt=True
    )
    body, _ = exporter.from_notebook_node(merged)
    return io.atomic_write(run_dir / REPORT_NAME, lambda tmp: tmp.write_text(body), force=True)
