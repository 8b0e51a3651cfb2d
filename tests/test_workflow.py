"""The YAML workflow runner: everything checked before anything is written; a run leaves its
resolved settings and a manifest; later steps see earlier results."""

import json
import textwrap

import pytest
import yaml
from typer.testing import CliRunner

from uavuq_bayes import workflow
from uavuq_bayes.cli import app
from uavuq_bayes.errors import InputError

runner = CliRunner()


def _echo(ctx, settings):
    """A test step: copies its input file and writes its settings."""
    ctx.log("echoing")
    if "data" in settings:
        ctx.write("copy.txt", lambda tmp: tmp.write_text(open(settings["data"]).read()))
    ctx.write_json(f"{ctx.step_id}.json", {"settings": settings, "seed": ctx.seed})
    return {"message": settings["message"], "seen": sorted(ctx.results)}


workflow.register_step(
    "test_echo",
    _echo,
    allowed_keys=("message", "data", "nested"),
    input_keys=("data",),
    defaults={"message": "hello", "nested": {"a": 1, "b": 2}},
)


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
    manifest = workflow.run_workflow(wf, out, log=logged.append)
    resolved = yaml.safe_load((out / "workflow.resolved.yaml").read_text())
    first, second = resolved["steps"]
    assert first["nested"] == {"a": 1, "b": 5} and first["message"] == "hello"
    assert first["data"] == str(data_file.resolve())  # relative to the workflow file
    assert second["id"] == "second" and "data" not in second
    assert first["seed"] == workflow.step_seed(7, "test_echo") != second["seed"]
    on_disk = json.loads((out / "manifest.json").read_text())
    assert on_disk == json.loads(workflow.to_json(manifest))
    assert on_disk["workflow"] == "demo" and on_disk["seed"] == 7
    assert {"python", "jax", "numpyro", "uavuq_bayes"} <= set(on_disk["versions"])
    steps = on_disk["steps"]
    assert [s["id"] for s in steps] == ["test_echo", "second"]
    assert steps[0]["outputs"] == ["copy.txt", "test_echo.json"] and steps[0]["wall_s"] >= 0
    assert steps[1]["outputs"] == ["second.json"]
    assert (out / "copy.txt").read_text() == "payload"
    assert "[1/2] test_echo: echoing" in logged


def test_steps_of_one_kind_run_under_their_own_ids(tmp_path):
    wf = _write(tmp_path, """\
        name: chain
        steps:
          - {step: test_echo, id: one}
          - {step: test_echo, id: two}
        """)  # fmt: skip
    out = tmp_path / "run"
    workflow.run_workflow(wf, out)
    manifest = json.loads((out / "manifest.json").read_text())
    assert [s["id"] for s in manifest["steps"]] == ["one", "two"]
    assert workflow.load_workflow(wf).steps[1].id == "two"


def test_step_results_are_passed_on_in_order(tmp_path):
    seen = []
    workflow.register_step(
        "test_probe", lambda ctx, s: seen.append(dict(ctx.results)), allowed_keys=()
    )
    wf = _write(tmp_path, "name: x\nsteps: [{step: test_echo, id: one}, {step: test_probe}]\n")
    workflow.run_workflow(wf, tmp_path / "run")
    assert seen == [{"one": {"message": "hello", "seen": []}}]


def test_the_same_seed_gives_the_same_step_seeds_and_reordering_keeps_them():
    assert workflow.step_seed(0, "fit") == workflow.step_seed(0, "fit")
    assert workflow.step_seed(0, "fit") != workflow.step_seed(1, "fit")
    assert workflow.step_seed(0, "fit") != workflow.step_seed(0, "forecast")


BAD = {
    "unknown top-level key": ("name: x\nsteps: [{step: test_echo}]\ncolour: red\n", "unknown key 'colour'"),
    "unknown step key": ("name: x\nsteps: [{step: test_echo, mesage: hi}]\n", r"steps\[0\] \(test_echo\): unknown key 'mesage'"),
    "unknown nested key": ("name: x\nsteps: [{step: test_echo, nested: {c: 3}}]\n", r"steps\[0\].nested: unknown key 'c'"),
    "missing input file": ("name: x\nsteps: [{step: test_echo, data: nope.csv}]\n", r"steps\[0\].data: input file 'nope.csv' not found"),
    "unknown step": ("name: x\nsteps: [{step: fly}]\n", "unknown step 'fly' .*paper_figures"),
    "duplicate id": ("name: x\nsteps: [{step: test_echo}, {step: test_echo}]\n", "duplicate step id 'test_echo'"),
    "no name": ("steps: [{step: test_echo}]\n", "'name' must be"),
    "no steps": ("name: x\nsteps: []\n", "'steps' must be a non-empty list"),
    "bad seed": ("name: x\nseed: -1\nsteps: [{step: test_echo}]\n", "seed must be a non-negative integer"),
    "not yaml": ("name: [x\n", "not valid YAML"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_workflow_stops_with_one_line_naming_the_file_and_key_and_writes_nothing(
    tmp_path, case
):
    text, message = BAD[case]
    wf = _write(tmp_path, text)
    out = tmp_path / "run"
    with pytest.raises(InputError, match=message) as err:
        workflow.run_workflow(wf, out)
    assert str(wf) in str(err.value) and "\n" not in str(err.value)
    assert not out.exists()


def test_cli_run_exits_2_with_one_line_for_a_missing_workflow_and_an_unknown_key(tmp_path):
    result = runner.invoke(app, ["run", str(tmp_path / "none.yaml"), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert result.output.strip().splitlines() == [
        f"uavuq: error: {tmp_path / 'none.yaml'}: workflow file not found"
    ]
    wf = _write(tmp_path, "name: x\nsteps: [{step: test_echo, oops: 1}]\n")
    result = runner.invoke(app, ["run", str(wf), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and "unknown key 'oops'" in result.output
    assert not (tmp_path / "o").exists()


def test_a_result_of_another_workflow_is_refused_unless_forced(tmp_path):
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
    first = workflow.run_workflow(wf, out)
    assert [s["skipped"] for s in first["steps"]] == [False, False, False]
    again = workflow.run_workflow(wf, out)
    assert [s["skipped"] for s in again["steps"]] == [True, True, True]
    assert again["steps"][2]["result"]["seen"] == ["a", "b"]  # recorded results passed on
    data.write_text("v2")  # an input's content changes: b and everything after it rerun
    changed = workflow.run_workflow(wf, out)
    assert [s["skipped"] for s in changed["steps"]] == [True, False, False]
    assert (out / "copy.txt").read_text() == "v2"
    (out / "c.json").unlink()  # a missing output makes its step rerun
    healed = workflow.run_workflow(wf, out)
    assert [s["skipped"] for s in healed["steps"]] == [True, True, False]
    forced = workflow.run_workflow(wf, out, force=True)
    assert not any(s["skipped"] for s in forced["steps"])


def test_a_broken_input_on_rerun_fails_with_one_line_and_leaves_earlier_results(tmp_path):
    data = tmp_path / "data.txt"
    data.write_text("v1")
    wf = _write(tmp_path, "name: x\nsteps: [{step: test_echo, message: m, data: data.txt}]\n")
    out = tmp_path / "run"
    workflow.run_workflow(wf, out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    data.unlink()
    result = runner.invoke(app, ["run", str(wf), "--out", str(out)])
    assert result.exit_code == 2 and "data.txt' not found" in result.output
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def _gated(ctx, settings):
    return {
        "gate": {
            "passed": settings["passed"],
            "failures": []
            if settings["passed"]
            else [{"variable": "R_o", "reason": "r_hat 1.05 > 1.01"}],
        }
    }


workflow.register_step("test_gated", _gated, allowed_keys=("passed",))


def test_a_failed_gate_is_gathered_and_the_cli_exits_3_with_results_written(tmp_path):
    wf = _write(tmp_path, "name: g\nsteps: [{step: test_gated, id: battery, passed: false}]\n")
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", str(wf), "--out", str(out)])
    assert result.exit_code == 3, result.output
    gate = json.loads((out / "gate.json").read_text())
    assert gate["battery"]["failures"][0]["variable"] == "R_o"
    assert json.loads((out / "manifest.json").read_text())["gate_passed"] is False


def test_registering_a_kind_twice_with_another_function_is_an_error():
    with pytest.raises(ValueError, match="already registered"):
        workflow.register_step("test_echo", lambda ctx, s: None, allowed_keys=())
    with pytest.raises(ValueError, match="reserved"):
        workflow.register_step("test_other", lambda ctx, s: None, allowed_keys=("id",))


def test_uncertainty_list_prints_the_registry():
    result = runner.invoke(app, ["uncertainty", "list"])
    assert result.exit_code == 0
    for name in ("q_mobile", "sigma_q_sp", "B", "lambda_switch", "C_q_multiplier", "solver_error"):
        assert f"\n{name} " in result.output


MISSION = __import__("pathlib").Path(__file__).resolve().parents[1] / "data" / "mission_survey.csv"
BAD_FORECAST = {
    "fractions not increasing": ("t_pred_fractions: [0.5, 0.2]", r"t_pred_fractions: an increasing list"),
    "fraction of 1": ("t_pred_fractions: [0.5, 1.0]", r"t_pred_fractions: an increasing list"),
    "flight without a truth": ("flight: {flight}", r"flight: .*no eod_true_s given"),
    "negative truth": ("flight: {flight}, eod_true_s: -5", r"eod_true_s: must be a positive"),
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
