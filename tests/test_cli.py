"""The command line: outputs, exit codes, and nothing written on bad input."""

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from uavuq_bayes.cli import app

runner = CliRunner()


def test_simulate_battery_to_eod_writes_csv_and_png(tmp_path):
    out, png = tmp_path / "traj.csv", tmp_path / "traj.png"
    result = runner.invoke(
        app,
        [
            "simulate",
            "battery",
            "--load",
            "current:2.0",
            "--until-eod",
            "--out",
            str(out),
            "--plot",
            str(png),
        ],
    )
    assert result.exit_code == 0, result.output
    frame = pd.read_csv(out)
    assert list(frame.columns)[:4] == ["time_s", "current_a", "voltage_v", "temperature_c"]
    assert frame["voltage_v"].iloc[-1] == pytest.approx(3.0, abs=1e-6)
    assert 3500 < frame["time_s"].iloc[-1] < 3650
    assert png.stat().st_size > 10_000


def test_existing_output_is_not_overwritten_without_force(tmp_path):
    out = tmp_path / "traj.csv"
    out.write_text("keep me")
    args = ["simulate", "battery", "--load", "current:1", "--t-end", "10", "--out", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 2
    assert out.read_text() == "keep me"
    assert runner.invoke(app, [*args, "--force"]).exit_code == 0
    assert len(pd.read_csv(out)) == 11


@pytest.mark.parametrize(
    ("params_yaml", "message"),
    [
        ("R_o: -0.1\n", "R_o must be positive"),
        ("battery:\n  q_mobile: 0\n", "q_mobile must be positive"),
        ("R_0: 0.1\n", "unknown parameter 'R_0'"),
    ],
)
def test_bad_params_file_exits_2_with_one_line_and_writes_nothing(tmp_path, params_yaml, message):
    params = tmp_path / "p.yaml"
    params.write_text(params_yaml)
    out = tmp_path / "traj.csv"
    result = runner.invoke(
        app,
        [
            "simulate",
            "battery",
            "--load",
            "current:2",
            "--t-end",
            "100",
            "--params",
            str(params),
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 2
    assert message in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert not out.exists()


def test_bad_profile_exits_2_and_names_the_row(tmp_path):
    profile = tmp_path / "mission.csv"
    profile.write_text("time_s,current_a\n0,1\n10,nan\n")
    out = tmp_path / "traj.csv"
    result = runner.invoke(
        app, ["simulate", "battery", "--load", str(profile), "--until-eod", "--out", str(out)]
    )
    assert result.exit_code == 2
    assert "row 2" in result.output and str(profile) in result.output
    assert not out.exists()


def _one_line_exit_2(result, *needles):
    assert result.exit_code == 2, result.output
    assert len(result.output.strip().splitlines()) == 1, result.output
    for needle in needles:
        assert needle in result.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--out", "{tmp}/a.csv", "--plot", "{tmp}/a.csv"], "the same file as --out"),
        (["--out", "{tmp}/folder", "--force"], "is a folder, not a file"),
        (["--out", "{tmp}/file.txt/a.csv"], "is not a folder"),
    ],
)
def test_clashing_or_impossible_output_paths_exit_2_before_any_work(tmp_path, args, message):
    (tmp_path / "folder").mkdir()
    (tmp_path / "file.txt").write_text("x")
    before = sorted(tmp_path.iterdir())
    result = runner.invoke(
        app,
        ["simulate", "battery", "--load", "current:2", "--t-end", "10"]
        + [a.format(tmp=tmp_path) for a in args],
    )
    _one_line_exit_2(result, message)
    assert sorted(tmp_path.iterdir()) == before


def test_forecast_whose_summary_csv_would_be_its_own_out_exits_2(tmp_path):
    out = tmp_path / "f.csv"
    result = runner.invoke(
        app,
        ["forecast", "eod", "--posterior", "absent.nc", "--profile", "data/mission_survey.csv",
         "--out", str(out)],
    )  # fmt: skip
    _one_line_exit_2(result, str(out), "the same file as --out")


def test_a_failing_plot_leaves_no_trajectory_either(tmp_path, monkeypatch):
    from uavuq_bayes.report import figures

    def broken(*args, **kwargs):
        raise RuntimeError("no plot today")

    monkeypatch.setattr(figures, "plot_battery_trajectory", broken)
    result = runner.invoke(
        app,
        ["simulate", "battery", "--load", "current:2", "--t-end", "10",
         "--out", str(tmp_path / "new" / "a.csv"), "--plot", str(tmp_path / "new" / "a.png")],
    )  # fmt: skip
    assert result.exit_code == 1
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("load", "message"),
    [
        ("current:1e9", "current 1e+09 A is more than the cell can deliver (at most 35.76 A"),
        ("power:1000", "power 1000 W is more than the cell can deliver (at most 37.47 W"),
        ("current:-2", "current must be non-negative (the model has no charger)"),
        ("power:-5", "power must be non-negative (the model has no charger)"),
    ],
)
def test_loads_the_cell_cannot_deliver_or_that_charge_it_exit_2(tmp_path, load, message):
    out = tmp_path / "a.csv"
    result = runner.invoke(
        app, ["simulate", "battery", "--load", load, "--t-end", "10", "--out", str(out)]
    )
    _one_line_exit_2(result, message)
    assert not out.exists()


def test_a_profile_row_beyond_the_cell_names_the_row_and_the_limit(tmp_path):
    profile = tmp_path / "p.csv"
    profile.write_text("time_s,current_a\n0,2\n10,1e6\n20,2\n")
    result = runner.invoke(
        app, ["simulate", "battery", "--load", str(profile), "--t-end", "30", "--out", "x.csv"]
    )
    _one_line_exit_2(result, f"{profile}: row 2: current 1e+06 A", "at most 35.76 A")
    negative = tmp_path / "n.csv"
    negative.write_text("time_s,power_w\n0,2\n10,-3\n")
    result = runner.invoke(
        app, ["simulate", "battery", "--load", str(negative), "--t-end", "30", "--out", "x.csv"]
    )
    _one_line_exit_2(result, f"{negative}: row 2: power -3 is negative")


@pytest.mark.parametrize(
    "args",
    [
        ["simulate", "battery", "--load", "current:2", "--t-end", "inf", "--out", "x.csv"],
        ["simulate", "battery", "--load", "current:2", "--t-end", "nan", "--out", "x.csv"],
        ["simulate", "battery", "--load", "current:2", "--until-eod", "--dt", "1e-6", "--out",
         "x.csv"],
        ["simulate", "powertrain", "--voltage", "11", "--duty", "0.5", "--t-end", "inf", "--out",
         "x.csv"],
    ],
)  # fmt: skip
def test_non_finite_or_endless_times_exit_2(args):
    result = runner.invoke(app, args)
    _one_line_exit_2(result)
    assert "np.float64" not in result.output


def test_a_discharge_that_stops_early_says_where_and_why(tmp_path):
    empty = runner.invoke(
        app, ["simulate", "battery", "--load", "current:2", "--t-end", "5000", "--dt", "50",
              "--out", str(tmp_path / "a.csv")],
    )  # fmt: skip
    assert empty.exit_code == 0, empty.output
    assert "uavuq: stopped at 36" in empty.stderr and "the cell is empty" in empty.stderr
    assert "before the 5000 s asked" in empty.stderr
    never = runner.invoke(
        app, ["simulate", "battery", "--load", "current:0", "--until-eod", "--dt", "50",
              "--out", str(tmp_path / "b.csv")],
    )  # fmt: skip
    assert never.exit_code == 0, never.output
    assert "end of discharge not reached by the 36000 s search horizon" in never.stderr


def test_version_and_one_line_usage_errors():
    version = runner.invoke(app, ["--version"])
    assert version.exit_code == 0 and version.output.startswith("uavuq 0.")
    for args, needle in [
        (["fit", "battery", "--bogus"], "No such option: --bogus"),
        (["fit", "battery", "--out", "x.nc"], "Missing option '--data'"),
        (["simulate", "battery", "--load", "current:1", "--dt", "abc", "--out", "x"], "--dt"),
        (["no-such-command"], "No such command"),
    ]:
        result = runner.invoke(app, args)
        _one_line_exit_2(result, "uavuq: error:", needle)
        assert "╭" not in result.output


def test_uncertainty_table_fits_a_100_column_terminal():
    from uavuq_bayes.uncertainty import taxonomy

    result = runner.invoke(app, ["uncertainty", "list"])
    assert result.exit_code == 0
    lines = result.output.splitlines()
    assert max(map(len, lines)) <= 100
    for q in taxonomy.select():
        assert any(line.startswith(q.name + " ") for line in lines), q.name


def test_the_installed_command_turns_the_users_compilation_cache_on(tmp_path):
    """The ``uavuq`` script is ``cli.main`` (not the bare Typer app): it keeps compiled
    programs in the user's cache folder."""
    import tomllib

    pyproject = Path(__file__).resolve().parents[1] / "pyproject.toml"
    scripts = tomllib.loads(pyproject.read_text())["project"]["scripts"]
    assert scripts["uavuq"] == "uavuq_bayes.cli:main"
    env = {k: v for k, v in os.environ.items() if k != "JAX_COMPILATION_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    done = subprocess.run(
        [sys.executable, "-c", "import sys; from uavuq_bayes.cli import main; "
         "sys.argv = ['uavuq', '--version']; main()"],
        capture_output=True, text=True, env=env,
    )  # fmt: skip
    assert done.returncode == 0 and done.stdout.startswith("uavuq "), done.stderr
    assert (tmp_path / "uavuq_bayes" / "jax").is_dir()


def test_the_command_line_keeps_compiled_programs_in_the_user_cache(tmp_path):
    script = (
        "import os, sys\n"
        "os.environ.pop('JAX_COMPILATION_CACHE_DIR', None)\n"
        "os.environ['XDG_CACHE_HOME'] = sys.argv[1]\n"
        "from uavuq_bayes.cli import use_compilation_cache\n"
        "print(use_compilation_cache())\n"
        "import jax\n"
        "print(float(jax.jit(lambda x: x * 3.0 + 1.0)(2.0)))\n"
    )

    def run(cache_home):
        return subprocess.run(
            [sys.executable, "-c", script, str(cache_home)], capture_output=True, text=True
        )

    done = run(tmp_path / "cache")
    assert done.returncode == 0, done.stderr
    folder = tmp_path / "cache" / "uavuq_bayes" / "jax"
    assert done.stdout.split() == [str(folder), "7.0"]
    assert any(folder.iterdir())  # the jitted program was written there
    blocked = tmp_path / "a_file"
    blocked.write_text("not a folder")
    done = run(blocked)
    assert done.returncode == 0 and done.stdout.split() == ["None", "7.0"], done.stderr


def test_run_shows_each_steps_phases_as_plain_lines_in_a_log(tmp_path):
    """``uavuq run`` hands its progress display to the steps: into a log (not a terminal) each
    phase is a plain line of its own, below the step's line."""
    from tests.posteriors import write_battery_posterior

    write_battery_posterior(tmp_path / "post.nc", 32)
    (tmp_path / "wf.yaml").write_text(
        "name: progress_check\nsteps:\n"
        f"  - {{step: forecast, id: forecast, posterior: {tmp_path / 'post.nc'}, "
        f"profile: {Path('data/mission_survey.csv').resolve()}, samples: 16}}\n"
    )
    result = runner.invoke(app, ["run", str(tmp_path / "wf.yaml"), "--out", str(tmp_path / "r")])
    assert result.exit_code == 0, result.output
    lines = result.stderr.splitlines()
    step = next(i for i, line in enumerate(lines) if line.startswith("[1/1] forecast"))
    phases = [line for line in lines[step:] if line.startswith("uavuq: ")]
    assert any(line.startswith("uavuq: reading the posterior") for line in phases)
    assert any(line.startswith("uavuq: sampling 16/16 (100 %)") for line in phases)
    assert "\r" not in result.stderr  # plain lines, not a redrawn terminal line
