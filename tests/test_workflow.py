"""The YAML workflow runner: everything checked before anything is written; a run leaves its
resolved settings and a manifest; later steps see earlier results; a failed gate blocks the
steps that read its posterior."""

import ast
import json
import textwrap
from collections import ChainMap
from pathlib import Path

import pytest
import yaml
from pydantic import Field
from typer.testing import CliRunner

from uavuq_bayes import extras, io, workflow
from uavuq_bayes.cli import app
from uavuq_bayes.errors import InputError
from uavuq_bayes.settings import InputFile, Settings
from uavuq_bayes.workflow import ReadsPosteriors, StepKind, StepSettings

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data"


class Nested(Settings):
    a: int = 1
    b: int = 2


class EchoSettings(StepSettings):
    message: str = "hello"
    data: InputFile | None = None
    nested: Nested = Field(default_factory=Nested)


def _echo(ctx, settings: EchoSettings):
    """A test step: copies its input file and writes its settings."""
    ctx.log("echoing")
    if settings.data is not None:
        ctx.write("copy.txt", lambda tmp: tmp.write_text(open(settings.data).read()))
    ctx.write_json(f"{ctx.step_id}.json", {"settings": settings.model_dump(), "seed": ctx.seed})
    return {"message": settings.message, "seen": sorted(ctx.results)}


class GatedSettings(StepSettings):
    passed: bool


def _gated(ctx, settings: GatedSettings):
    failures = [] if settings.passed else [{"variable": "R_o", "reason": "r_hat 1.05 > 1.01"}]
    return {"posterior": "none.nc", "gate": {"passed": settings.passed, "failures": failures}}


class ReaderSettings(ReadsPosteriors):
    from_step: str


def _reader(ctx, settings: ReaderSettings):
    ctx.write_json(f"{ctx.step_id}.json", {"read": settings.from_step})
    return {"read": settings.from_step}


ECHO = StepKind("test_echo", EchoSettings, _echo, inputs=("data",))
GATED = StepKind("test_gated", GatedSettings, _gated, gives_posterior=True)
READER = StepKind("test_reader", ReaderSettings, _reader, posterior_from=("from_step",))
TEST_KINDS = {k.name: k for k in (ECHO, GATED, READER)}
INSTALLED = workflow.installed_kinds()


def kinds(*extra: StepKind):
    """The installed kinds and the test kinds (and ``extra``)."""
    return ChainMap({k.name: k for k in extra}, TEST_KINDS, INSTALLED)


@pytest.fixture
def cli_kinds(monkeypatch):
    """``uavuq run`` with the test kinds besides the installed ones."""
    monkeypatch.setattr(workflow, "installed_kinds", kinds)


def _write(tmp_path, text, name="wf.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


@pytest.fixture
def data_file(tmp_path):
    path = tmp_path / "data.txt"
    path.write_text("payload")
    return path


def test_a_run_writes_resolved_settings_manifest_and_step_outputs(tmp_path, data_file):
    wf = _write(tmp_path, """\
        name: demo
        seed: 7
        steps:
          - step: test_echo
            data: data.txt
            nested: {b: 5}
          - step: test_echo
            id: second
            message: again
        """)  # fmt: skip
    out = tmp_path / "run"
    logged = []
    manifest = workflow.run_workflow(wf, out, log=logged.append, kinds=kinds())
    resolved = yaml.safe_load((out / "workflow.resolved.yaml").read_text())
    first, second = resolved["steps"]
    assert first["nested"] == {"a": 1, "b": 5} and first["message"] == "hello"
    assert first["data"] == str(data_file.resolve())  # relative to the workflow file
    assert second["id"] == "second" and "data" not in second
    assert first["seed"] == workflow.step_seed(7, "test_echo") != second["seed"]
    on_disk = json.loads((out / "manifest.json").read_text())
    assert on_disk == json.loads(io.to_json(manifest))
    assert on_disk["workflow"] == "demo" and on_disk["seed"] == 7
    assert {"python", "jax", "numpyro", "pydantic", "uavuq_bayes"} <= set(on_disk["versions"])
    steps = on_disk["steps"]
    assert [s["id"] for s in steps] == ["test_echo", "second"]
    assert steps[0]["outputs"] == ["copy.txt", "test_echo.json"] and steps[0]["wall_s"] >= 0
    assert steps[1]["outputs"] == ["second.json"]
    assert (out / "copy.txt").read_text() == "payload"
    assert "[1/2] test_echo: echoing" in logged


def test_the_resolved_workflow_loads_again_to_the_same_steps(tmp_path, data_file):
    wf = _write(tmp_path, "name: x\nsteps: [{step: test_echo, data: data.txt, nested: {a: 3}}]\n")
    workflow.run_workflow(wf, tmp_path / "run", kinds=kinds())
    again = workflow.load_workflow(tmp_path / "run" / "workflow.resolved.yaml", kinds=kinds())
    assert again.resolved() == workflow.load_workflow(wf, kinds=kinds()).resolved()


def test_steps_of_one_kind_run_under_their_own_ids(tmp_path):
    wf = _write(tmp_path, """\
        name: chain
        steps:
          - {step: test_echo, id: one}
          - {step: test_echo, id: two}
        """)  # fmt: skip
    out = tmp_path / "run"
    workflow.run_workflow(wf, out, kinds=kinds())
    manifest = json.loads((out / "manifest.json").read_text())
    assert [s["id"] for s in manifest["steps"]] == ["one", "two"]
    assert workflow.load_workflow(wf, kinds=kinds()).steps[1].id == "two"


def test_step_results_are_passed_on_in_order(tmp_path):
    seen = []
    probe = StepKind("test_probe", StepSettings, lambda ctx, s: seen.append(dict(ctx.results)))
    wf = _write(tmp_path, "name: x\nsteps: [{step: test_echo, id: one}, {step: test_probe}]\n")
    workflow.run_workflow(wf, tmp_path / "run", kinds=kinds(probe))
    assert seen == [{"one": {"message": "hello", "seen": []}}]


def test_the_same_seed_gives_the_same_step_seeds_and_reordering_keeps_them():
    assert workflow.step_seed(0, "fit") == workflow.step_seed(0, "fit")
    assert workflow.step_seed(0, "fit") != workflow.step_seed(1, "fit")
    assert workflow.step_seed(0, "fit") != workflow.step_seed(0, "forecast")


BAD = {
    "unknown top-level key": ("name: x\nsteps: [{step: test_echo}]\ncolour: red\n", r"wf.yaml: unknown key 'colour' \(allowed: name, seed, steps\)"),
    "unknown step key": ("name: x\nsteps: [{step: test_echo, mesage: hi}]\n", r"unknown key 'steps\[0\].mesage' \(allowed: step, id, seed, message"),
    "unknown nested key": ("name: x\nsteps: [{step: test_echo, nested: {c: 3}}]\n", r"unknown key 'steps\[0\].nested.c' \(allowed: a, b\)"),
    "wrong type": ("name: x\nsteps: [{step: test_echo}, {step: test_echo, id: b, message: 5}]\n", r"wf.yaml: steps\[1\].message: input should be a valid string, got 5"),
    "missing input file": ("name: x\nsteps: [{step: test_echo, data: nope.csv}]\n", r"steps\[0\].data: input file 'nope.csv' not found"),
    "unknown step": ("name: x\nsteps: [{step: fly}]\n", r"steps\[0\].step: unknown step 'fly' .*paper_figures"),
    "no step kind": ("name: x\nsteps: [{id: a}]\n", r"steps\[0\].step: required"),
    "step not a mapping": ("name: x\nsteps: [fit]\n", r"steps\[0\]: input should be a valid dictionary"),
    "duplicate id": ("name: x\nsteps: [{step: test_echo}, {step: test_echo}]\n", "duplicate step id 'test_echo'"),
    "no name": ("steps: [{step: test_echo}]\n", "name: required but not given"),
    "no steps": ("name: x\nsteps: []\n", "steps: list should have at least 1 item"),
    "bad seed": ("name: x\nseed: -1\nsteps: [{step: test_echo}]\n", "seed: input should be greater than or equal to 0, got -1"),
    "bad step seed": ("name: x\nsteps: [{step: test_echo, seed: 1.5}]\n", r"steps\[0\].seed: input should be a valid integer, got 1.5"),
    "not yaml": ("name: [x\n", "not valid YAML"),
    "from_step names no step": ("name: x\nsteps: [{step: test_reader, from_step: fit}]\n", r"steps\[0\].from_step: 'fit' names no earlier fit step \(there is none\)"),
    "from_step names a later fit": ("name: x\nsteps: [{step: test_reader, from_step: g}, {step: test_gated, id: g, passed: true}]\n", r"steps\[0\].from_step: 'g' names no earlier fit step"),
    "from_step names no fit": ("name: x\nsteps: [{step: test_gated, id: g, passed: true}, {step: test_echo, id: e}, {step: test_reader, from_step: e}]\n", r"steps\[2\].from_step: 'e' names no earlier fit step \(earlier fit steps: g\)"),
    "fit with bad warmup": ("name: x\nsteps: [{step: fit, component: battery, data: [" + str(DATA / "battery_cc_2a.csv") + "], warmup: 0}]\n", r"steps\[0\].warmup: input should be greater than or equal to 1, got 0"),
    "fit of an unknown component": ("name: x\nsteps: [{step: fit, component: esc, data: [" + str(DATA / "battery_cc_2a.csv") + "]}]\n", r"steps\[0\].component: input should be 'battery' or 'motor'"),
    "assess from no step": ("name: x\nsteps: [{step: assess, from_steps: [battery]}]\n", r"steps\[0\].from_steps: 'battery' names no earlier fit step"),
    "assess of nothing": ("name: x\nsteps: [{step: assess}]\n", r"steps\[0\]: give posteriors \(files\) or from_steps"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_workflow_stops_with_one_line_naming_the_file_and_key_and_writes_nothing(
    tmp_path, case
):
    text, message = BAD[case]
    wf = _write(tmp_path, text)
    out = tmp_path / "run"
    with pytest.raises(InputError, match=message) as err:
        workflow.run_workflow(wf, out, kinds=kinds())
    assert str(err.value).startswith(str(wf)) and "\n" not in str(err.value)
    assert not out.exists()


def test_a_run_folder_that_cannot_be_written_is_refused_before_any_step(tmp_path, monkeypatch):
    ran = []
    spy = StepKind("test_spy", StepSettings, lambda ctx, s: ran.append(ctx.step_id))
    wf = _write(tmp_path, "name: x\nsteps: [{step: test_spy}]\n")
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    with pytest.raises(InputError, match="a_file: exists and is not a directory"):
        workflow.run_workflow(wf, blocker, kinds=kinds(spy))
    with pytest.raises(InputError, match=r"run: cannot be created, .*a_file is not a directory"):
        workflow.run_workflow(wf, blocker / "run", kinds=kinds(spy))
    # Permissions through os.access: the tests may run as root, who may write anywhere.
    monkeypatch.setattr(workflow.os, "access", lambda path, mode: False)
    with pytest.raises(InputError, match=r"new/run: cannot be created in .* \(permission denied\)"):
        workflow.run_workflow(wf, tmp_path / "new" / "run", kinds=kinds(spy))
    assert ran == [] and not (tmp_path / "new").exists()


def test_a_report_step_without_the_report_extra_is_refused_before_anything_runs(
    tmp_path, monkeypatch
):
    found = extras.importlib.util.find_spec
    monkeypatch.setattr(extras.importlib.util, "find_spec",
                        lambda name, *a: None if name == "nbconvert" else found(name, *a))  # fmt: skip
    wf = _write(tmp_path, "name: x\nsteps: [{step: test_echo}, {step: report}]\n")
    with pytest.raises(InputError) as err:
        workflow.run_workflow(wf, tmp_path / "run", kinds=kinds())
    assert str(err.value) == (
        f"{wf}: steps[1]: step 'report' needs nbconvert: install the 'report' extra "
        "(pip install 'uavuq_bayes[report]')"
    )
    assert not (tmp_path / "run").exists()


def test_cli_run_exits_2_with_one_line_for_a_missing_workflow_and_an_unknown_key(tmp_path):
    result = runner.invoke(app, ["run", str(tmp_path / "none.yaml"), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert result.output.strip().splitlines() == [
        f"uavuq: error: {tmp_path / 'none.yaml'}: workflow file not found"
    ]
    wf = _write(tmp_path, "name: x\nsteps: [{step: report, oops: 1}]\n")
    result = runner.invoke(app, ["run", str(wf), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and "unknown key 'steps[0].oops'" in result.output
    assert not (tmp_path / "o").exists()


def test_a_result_of_another_workflow_is_refused_unless_forced(tmp_path, cli_kinds):
    out = tmp_path / "run"
    out.mkdir()
    (out / "precious.txt").write_text("keep")
    wf = _write(tmp_path, "name: x\nsteps: [{step: test_echo, message: first}]\n")
    result = runner.invoke(app, ["run", str(wf), "--out", str(out)])
    assert result.exit_code == 2 and "not a run of workflow 'x'; pass --force" in result.output
    assert sorted(p.name for p in out.iterdir()) == ["precious.txt"]
    result = runner.invoke(app, ["run", str(wf), "--out", str(out), "--force"])
    assert result.exit_code == 0, result.output
    assert (out / "precious.txt").read_text() == "keep"


def test_unchanged_steps_are_skipped_and_a_changed_step_reruns_with_those_after_it(tmp_path):
    data = tmp_path / "data.txt"
    data.write_text("v1")
    text = (
        "name: x\nsteps:\n"
        "  - {step: test_echo, id: a, message: one}\n"
        "  - {step: test_echo, id: b, message: two, data: data.txt}\n"
        "  - {step: test_echo, id: c, message: three}\n"
    )
    wf = _write(tmp_path, text)
    out = tmp_path / "run"
    first = workflow.run_workflow(wf, out, kinds=kinds())
    assert [s["skipped"] for s in first["steps"]] == [False, False, False]
    again = workflow.run_workflow(wf, out, kinds=kinds())
    assert [s["skipped"] for s in again["steps"]] == [True, True, True]
    assert again["steps"][2]["result"]["seen"] == ["a", "b"]  # recorded results passed on
    data.write_text("v2")  # an input's content changes: b and everything after it rerun
    changed = workflow.run_workflow(wf, out, kinds=kinds())
    assert [s["skipped"] for s in changed["steps"]] == [True, False, False]
    assert (out / "copy.txt").read_text() == "v2"
    (out / "c.json").unlink()  # a missing output makes its step rerun
    healed = workflow.run_workflow(wf, out, kinds=kinds())
    assert [s["skipped"] for s in healed["steps"]] == [True, True, False]
    wf.write_text(text.replace("message: two", "message: deux"))  # a changed setting
    edited = workflow.run_workflow(wf, out, kinds=kinds())
    assert [s["skipped"] for s in edited["steps"]] == [True, False, False]
    forced = workflow.run_workflow(wf, out, force=True, kinds=kinds())
    assert not any(s["skipped"] for s in forced["steps"])


def test_a_broken_input_on_rerun_fails_with_one_line_and_leaves_earlier_results(
    tmp_path, cli_kinds
):
    data = tmp_path / "data.txt"
    data.write_text("v1")
    wf = _write(tmp_path, "name: x\nsteps: [{step: test_echo, message: m, data: data.txt}]\n")
    out = tmp_path / "run"
    workflow.run_workflow(wf, out, kinds=kinds())
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    data.unlink()
    result = runner.invoke(app, ["run", str(wf), "--out", str(out)])
    assert result.exit_code == 2 and "data.txt' not found" in result.output
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_a_failed_gate_is_gathered_and_the_cli_exits_3_with_results_written(tmp_path, cli_kinds):
    wf = _write(tmp_path, "name: g\nsteps: [{step: test_gated, id: battery, passed: false}]\n")
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", str(wf), "--out", str(out)])
    assert result.exit_code == 3, result.output
    gate = json.loads((out / "gate.json").read_text())
    assert gate["battery"]["failures"][0]["variable"] == "R_o"
    assert json.loads((out / "manifest.json").read_text())["gate_passed"] is False


def test_a_failed_gate_blocks_the_steps_reading_its_posterior_unless_allowed(tmp_path):
    wf = _write(tmp_path, """\
        name: g
        steps:
          - {step: test_gated, id: good, passed: true}
          - {step: test_gated, id: bad, passed: false}
          - {step: test_reader, id: on_good, from_step: good}
          - {step: test_reader, id: on_bad, from_step: bad}
          - {step: test_reader, id: anyway, from_step: bad, allow_failed_gate: true}
          - {step: test_echo, id: report}
        """)  # fmt: skip
    out = tmp_path / "run"
    logged = []
    manifest = workflow.run_workflow(wf, out, log=logged.append, kinds=kinds())
    records = {r["id"]: r for r in manifest["steps"]}
    assert manifest["gate_passed"] is False and manifest["complete"]
    assert "blocked_by" not in records["on_good"] and records["on_good"]["outputs"]
    blocked = records["on_bad"]
    assert blocked["blocked_by"] == "bad"
    assert blocked["outputs"] == [] and blocked["result"] is None
    assert not (out / "on_bad.json").exists()
    assert records["anyway"]["ran_on_failed_gate"] == "bad" and (out / "anyway.json").is_file()
    assert "blocked_by" not in records["anyway"]
    assert records["report"]["result"]["seen"] == ["anyway", "bad", "good", "on_bad", "on_good"]
    assert any("on_bad (test_reader): not run, the gate of 'bad' failed" in m for m in logged)
    again = workflow.run_workflow(wf, out, kinds=kinds())  # still blocked on a rerun
    assert {r["id"]: r.get("blocked_by") for r in again["steps"]}["on_bad"] == "bad"


def test_a_workflow_whose_fit_fails_the_gate_exits_3_with_its_forecast_blocked(tmp_path):
    """A real fit too short to pass (the suite's small fit: 2 chains of 60 draws cannot reach
    ESS 400)."""
    from tests.posteriors import TINY_BATTERY_FIT, tiny_battery_file

    data = tiny_battery_file(tmp_path / "data")
    wf = _write(tmp_path, f"""\
        name: tiny
        steps:
          - {{step: fit, id: battery, component: battery, data: [{data}],
              chains: {TINY_BATTERY_FIT["chains"]}, warmup: {TINY_BATTERY_FIT["warmup"]},
              draws: {TINY_BATTERY_FIT["draws"]}}}
          - {{step: forecast, from_step: battery, profile: {DATA / "mission_survey.csv"},
              samples: 10}}
        """)  # fmt: skip
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", str(wf), "--out", str(out)])
    assert result.exit_code == 3, result.output
    manifest = json.loads((out / "manifest.json").read_text())
    fit, forecast = manifest["steps"]
    assert fit["result"]["gate"]["passed"] is False and (out / "battery_posterior.nc").is_file()
    assert forecast["blocked_by"] == "battery"
    assert forecast["outputs"] == [] and forecast["result"] is None
    assert not (out / "forecast.nc").exists()


def test_a_step_kind_names_only_fields_of_its_settings():
    with pytest.raises(TypeError, match="not fields of its settings"):
        StepKind("test_bad", EchoSettings, _echo, inputs=("path",))
    with pytest.raises(TypeError, match="must be ReadsPosteriors"):
        StepKind("test_bad", EchoSettings, _echo, posterior_from=("message",))


def test_every_installed_kind_is_a_step_object_of_its_own_module():
    installed = workflow.installed_kinds()
    assert set(installed) == {"fit", "forecast", "assess", "report", "paper_figures",
                              "sensitivity"}  # fmt: skip
    for name in installed:
        kind = installed[name]
        assert kind.name == name and kind.run.__module__ == f"uavuq_bayes.steps.{name}"


def test_no_library_module_imports_the_workflow_runner_or_registers_anything():
    src = ROOT / "src" / "uavuq_bayes"
    top = {src / "cli.py", src / "workflow.py"}
    for path in src.rglob("*.py"):
        if path in top or src / "steps" in path.parents:
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                names = [f"{node.module}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            assert not any(n.startswith("uavuq_bayes.workflow") for n in names), path
        assert "register_step" not in path.read_text(), path


def test_uncertainty_list_prints_the_registry():
    result = runner.invoke(app, ["uncertainty", "list"])
    assert result.exit_code == 0
    for name in ("q_mobile", "sigma_q_sp", "B", "lambda_switch", "C_q_multiplier", "solver_error"):
        assert f"\n{name} " in result.output


MISSION = DATA / "mission_survey.csv"
BAD_FORECAST = {
    "fractions not increasing": ("t_pred_fractions: [0.5, 0.2]", r"steps\[0\].t_pred_fractions: must increase"),
    "fraction of 1": ("t_pred_fractions: [0.5, 1.0]", r"steps\[0\].t_pred_fractions\[1\]: input should be less than 1"),
    "no fractions": ("t_pred_fractions: []", r"t_pred_fractions: list should have at least 1 item"),
    "flight without a truth": ("flight: {flight}", r"steps\[0\].flight: .*flight.csv: no eod_true_s given"),
    "negative truth": ("flight: {flight}, eod_true_s: -5", r"steps\[0\].eod_true_s: input should be greater than 0"),
    "no samples": ("samples: 0", r"steps\[0\].samples: input should be greater than or equal to 1"),
    "two posteriors": ("from_step: battery", r"steps\[0\]: give posterior \(a file\) or from_step"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(BAD_FORECAST))
def test_a_bad_forecast_assessment_is_refused_before_anything_runs(tmp_path, case):
    """The forecast step's flight assessment: its keys are checked up front, named in one line."""
    extra, message = BAD_FORECAST[case]
    flight = tmp_path / "flight.csv"  # a flight with no manifest beside it: no known EOD
    flight.write_text("time_s,current_a,voltage_v\n0,1.0,4.1\n1,1.0,4.0\n")
    step = (
        f"step: forecast, posterior: {MISSION}, profile: {MISSION}, {extra.format(flight=flight)}"
    )
    wf = _write(tmp_path, f"name: x\nsteps: [{{{step}}}]\n")
    with pytest.raises(InputError, match=message) as err:
        workflow.run_workflow(wf, tmp_path / "run")
    assert str(wf) in str(err.value) and "\n" not in str(err.value)
    assert not (tmp_path / "run").exists()
