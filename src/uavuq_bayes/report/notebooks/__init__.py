"""Notebook reports: execute the parameterised notebooks on a run directory, gather one HTML.

The notebooks ship inside this package (``calibration.ipynb``, ``forecast.ipynb``,
``diagnosis.ipynb`` beside this file, found through :mod:`importlib.resources`), so an installed
wheel builds a report as the checkout does. Each takes one papermill parameter, ``run_dir``, and
reads the artefacts it reports on from there (posteriors, forecasts, detection tables). A
notebook is executed only when the artefacts it needs exist, so a partial run still gets a
report of what it has. The executed notebooks are kept under ``RUN_DIR/notebooks/`` and
concatenated behind a generated first screen — the answers of :mod:`uavuq_bayes.report.summary`
(mission, fault monitor, calibration), then the diagnostics gate and the run record — into one
self-contained ``RUN_DIR/report.html`` (figures embedded as data URIs; code cells hidden).
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import nbformat

from uavuq_bayes import io
from uavuq_bayes.errors import InputError
from uavuq_bayes.report import summary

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


@contextlib.contextmanager
def notebook_source(name: str, notebook_dir: Path | None = None) -> Iterator[Path]:
    """The file of notebook ``name``: shipped in this package, or in ``notebook_dir``."""
    if notebook_dir is not None:
        path = Path(notebook_dir) / f"{name}.ipynb"
        if not path.is_file():
            raise InputError(f"{path}: report notebook not found")
        yield path
        return
    shipped = resources.files(__name__).joinpath(f"{name}.ipynb")
    if not shipped.is_file():
        raise InputError(f"{name}.ipynb: report notebook not found in the installed package")
    with resources.as_file(shipped) as path:
        yield path


def applicable(run_dir: Path) -> list[ReportNotebook]:
    """The report notebooks whose artefacts exist in ``run_dir``."""
    return [nb for nb in NOTEBOOKS if any((run_dir / need).exists() for need in nb.needs)]


def execute(
    name: str,
    run_dir: Path,
    out_path: Path,
    *,
    notebook_dir: Path | None = None,
    timeout: int = 900,
) -> Path:
    """Execute notebook ``name`` with ``run_dir`` as its parameter, writing ``out_path``."""
    import papermill

    with notebook_source(name, notebook_dir) as source, io.atomic_path(out_path, force=True) as tmp:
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


def _gate_section(run_dir: Path, screen: summary.FirstScreen) -> str:
    """The gate of every fit, from its posterior file's own attributes (``gate.json`` only for a
    fit whose posterior is not in the folder)."""
    rows = {
        f.file.removesuffix("_posterior.nc"): (f.gate_passed, list(f.failures)) for f in screen.fits
    }
    for fit_id, gate in read_gates(run_dir).items():
        if fit_id not in rows:
            failures = [f"{f['variable']}: {f['reason']}" for f in gate["failures"]]
            rows[fit_id] = (bool(gate["passed"]), failures)
    if not rows:
        return "## Diagnostics gate: not run\nThis run has no NUTS calibration.\n"
    recorded = [passed for passed, _ in rows.values() if passed is not None]
    if recorded and all(recorded) and len(recorded) == len(rows):
        head = (
            '## <span style="color:#1a7f37">Diagnostics gate PASSED</span>\n'
            "R-hat ≤ 1.01, bulk and tail ESS ≥ 400 and no divergences, for every calibration."
        )
    elif recorded and not all(recorded):
        head = (
            '## <span style="color:#cf222e">Diagnostics gate FAILED</span>\n'
            "Do not trust these posteriors before reading the failures below."
        )
    else:
        head = "## Diagnostics gate: not recorded\nA posterior file records no gate verdict."
    table = ["| calibration | gate | failures |", "|---|---|---|"]
    for fit_id, (passed, failures) in rows.items():
        verdict = "not recorded" if passed is None else "passed" if passed else "FAILED"
        table.append(f"| {fit_id} | {verdict} | {'; '.join(failures) or 'none'} |")
    return head + "\n\n" + "\n".join(table) + "\n"


def _run_record(run_dir: Path, executed: list[ReportNotebook]) -> str:
    lines = ["## Run record"]
    manifest = run_dir / "manifest.json"
    if manifest.is_file():
        record = json.loads(manifest.read_text())
        lines.append("| step | kind | wall time (s) | note |")
        lines.append("|---|---|---:|---|")
        for s in record.get("steps", []):
            note = (
                f"not run: fit `{s['blocked_by']}` failed its gate" if s.get("blocked_by")
                else f"ran on the failed gate of `{s['ran_on_failed_gate']}`"
                if s.get("ran_on_failed_gate") else "unchanged, skipped" if s.get("skipped") else ""
            )  # fmt: skip
            lines.append(f"| `{s['id']}` | {s['step']} | {s['wall_s']:.1f} | {note} |")
    sections = ", ".join(f"[{nb.title}](#{summary.SECTION[nb.name]})" for nb in executed)
    lines += ["", f"Sections: {sections}."]
    return "\n".join(lines) + "\n"


def _front_matter(run_dir: Path, executed: list[ReportNotebook]) -> list[nbformat.NotebookNode]:
    screen = summary.read(run_dir)
    return [
        nbformat.v4.new_markdown_cell(summary.markdown(screen)),
        nbformat.v4.new_markdown_cell(_gate_section(run_dir, screen)),
        nbformat.v4.new_markdown_cell(_run_record(run_dir, executed)),
    ]


def build_report(
    run_dir: str | Path,
    *,
    notebook_dir: Path | None = None,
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
    merged.cells.extend(_front_matter(run_dir, todo))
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
