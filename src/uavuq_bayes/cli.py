"""``uavuq``: the command-line face of uavuq_bayes.

Commands are thin: parse, call the library, write atomically. Exit codes (DESIGN.md): 0
success; 2 bad input or usage (one line on stderr naming the file, row or key, nothing
written); 3 results written but the inference diagnostics gate failed; 1 anything unexpected;
130 interrupted (Ctrl-C: one line, no partial output).

Every output path of a command is planned and checked before any work (:class:`io.Outputs`),
and the outputs are renamed into place together at the end.
"""

from __future__ import annotations

import functools
import math
import os
import sys
from pathlib import Path

import typer
from typer.core import TyperGroup

try:  # typer vendors its own click; its commands raise that click's exceptions
    from typer._click import exceptions as click_errors
except ImportError:  # pragma: no cover - typer releases that use click itself
    from click import exceptions as click_errors

from uavuq_bayes.errors import InputError
from uavuq_bayes.interrupt import interrupts_end_the_process

EXIT_BAD_INPUT = 2
EXIT_GATE_FAILED = 3
MAX_ROWS = 1_000_000  # rows of a simulated trajectory: beyond, raise --dt


class _Commands(TyperGroup):
    """Typer's command group with one-line usage errors and Ctrl-C ending the process."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        try:
            with interrupts_end_the_process():
                code = super().main(
                    args, prog_name or "uavuq", complete_var, standalone_mode=False, **extra
                )
        except click_errors.NoArgsIsHelpError as err:  # the help is printed already
            code = err.exit_code
        except click_errors.UsageError as err:
            where = f"{err.ctx.command_path}: " if err.ctx is not None else ""
            hint = " (see --help)" if err.ctx is not None else ""
            typer.echo(f"uavuq: error: {where}{err.format_message()}{hint}", err=True)
            code = EXIT_BAD_INPUT
        except click_errors.ClickException as err:
            typer.echo(f"uavuq: error: {err.format_message()}", err=True)
            code = err.exit_code
        except typer.Abort:
            typer.echo("uavuq: aborted", err=True)
            code = 1
        code = code if isinstance(code, int) else 0
        if standalone_mode:
            sys.exit(code)
        return code


def _version(value: bool) -> None:
    if value:
        from uavuq_bayes import __version__

        typer.echo(f"uavuq {__version__}")
        raise typer.Exit()


app = typer.Typer(
    cls=_Commands,
    help="Bayesian uncertainty quantification for small-UAV electric powertrains.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.callback()
def _options(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """Bayesian uncertainty quantification for small-UAV electric powertrains."""


simulate_app = typer.Typer(help="Simulate the physics models.", no_args_is_help=True)
app.add_typer(simulate_app, name="simulate")


def fail(message: str) -> typer.Exit:
    """Print one line to stderr and return the exit-2 exception to raise."""
    typer.echo(f"uavuq: error: {message}", err=True)
    return typer.Exit(EXIT_BAD_INPUT)


def note(message: str) -> None:
    """One line on stderr about how a command went (an early stop, a limit reached)."""
    typer.echo(f"uavuq: {message}", err=True)


def handles_input_errors(command):
    """Turn :class:`InputError` into one line on stderr and exit code 2."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except InputError as err:
            raise fail(str(err)) from None

    return wrapper


def _positive_finite(name: str, value: float | None) -> None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise InputError(f"{name} must be a positive finite number, got {value:g}")


def _check_rows(t_end: float, dt: float) -> None:
    rows = t_end / dt + 1
    if rows > MAX_ROWS:
        raise InputError(
            f"--t-end {t_end:g} s at --dt {dt:g} s gives {rows:.3g} rows; at most {MAX_ROWS} "
            "(raise --dt)"
        )


def read_params_file(path: Path | None, section: str) -> dict:
    """Read ``section`` of a YAML parameter file (or the whole file if it has no sections)."""
    if path is None:
        return {}
    from uavuq_bayes.settings import read_yaml

    content = read_yaml(path, "parameter file")
    return content.get(section, content) if section in content else content


def build_params(cls, overrides: dict, source: str):
    """Instantiate a parameter Module from defaults plus ``overrides``, naming unknown keys."""
    import dataclasses

    known = {f.name for f in dataclasses.fields(cls)}
    for key, value in overrides.items():
        if key not in known:
            raise InputError(
                f"{source}: unknown parameter {key!r} (known: {', '.join(sorted(known))})"
            )
        if not isinstance(value, (int, float, list)) or isinstance(value, bool):
            raise InputError(f"{source}: parameter {key!r} must be a number, got {value!r}")
    return cls(**overrides)


@simulate_app.command("battery")
@handles_input_errors
def simulate_battery(
    load: str = typer.Option(
        ..., help="current:A, power:W, or a CSV profile (time_s + current_a|power_w)."
    ),
    out: Path = typer.Option(..., help="Trajectory CSV to write."),
    dt: float = typer.Option(1.0, help="Output sampling step (s); integration is adaptive."),
    t_end: float | None = typer.Option(None, help="Stop time (s)."),
    until_eod: bool = typer.Option(
        False, "--until-eod", help="Stop at end of discharge (V < V_EOD)."
    ),
    params: Path | None = typer.Option(
        None, help="YAML file of battery parameters (section 'battery' or top level)."
    ),
    plot: Path | None = typer.Option(None, help="PNG of voltage, current and temperature."),
    force: bool = typer.Option(False, help="Overwrite existing outputs."),
) -> None:
    """Discharge one cell under a load and write time_s,current_a,voltage_v,temperature_c.

    A load the cell cannot deliver, or a charging one, is refused; a discharge that ends before
    it was asked to (the cell empty, the solver's step limit, no EOD with --until-eod) says on
    stderr where and why.
    """
    from uavuq_bayes import inputs, io, physical, solve
    from uavuq_bayes.physics import battery as bat

    if t_end is None and not until_eod:
        raise InputError("give --t-end S or --until-eod")
    _positive_finite("--dt", dt)
    _positive_finite("--t-end", t_end)
    _check_rows(solve.T_MAX if t_end is None else t_end, dt)
    with io.Outputs(force) as outputs:
        outputs.add(out, "--out")
        if plot is not None:
            outputs.add(plot, "--plot")
        cell = physical.check(
            build_params(bat.BatteryParams, read_params_file(params, "battery"), str(params)),
            str(params or "defaults"),
        )
        the_load = inputs.parse_load(load)
        solve.check_load(cell, the_load, load if Path(load).is_file() else f"load {load!r}")

        import numpy as np
        import pandas as pd

        result = solve.battery_trajectory(cell, the_load, t_end, dt=dt, until_eod=until_eod)
        eod = float(result.pop("eod_s"))
        stop = result.pop("stop")
        frame = pd.DataFrame({k: np.asarray(v) for k, v in result.items()})
        outputs.write(out, lambda tmp: frame.to_csv(tmp, index=False, float_format="%.9g"))
        if plot is not None:
            from uavuq_bayes.report.figures import plot_battery_trajectory

            outputs.write(plot, lambda tmp: plot_battery_trajectory(frame, tmp, eod_s=eod))
    if stop is not None:
        note(stop.message())
    eod_note = f", end of discharge at {eod:.1f} s" if math.isfinite(eod) else ""
    typer.echo(f"wrote {out} ({len(frame)} rows{eod_note})")
    if plot is not None:
        typer.echo(f"wrote {plot}")


POWERTRAIN_SECTIONS = ("motor", "esc", "propeller", "battery")


def read_powertrain_params(path: Path | None, with_battery: bool):
    """PowertrainParams from a YAML file with sections motor/esc/propeller/battery and an
    optional top-level ``n_series`` (all optional; defaults: physics/powertrain.py)."""
    from uavuq_bayes import physical
    from uavuq_bayes.physics import battery as bat
    from uavuq_bayes.physics import esc, motor, powertrain, propeller

    content = read_params_file(path, "powertrain")
    source = str(path)
    for key in content:
        if key not in (*POWERTRAIN_SECTIONS, "n_series"):
            raise InputError(
                f"{source}: unknown key {key!r} (known: {', '.join(POWERTRAIN_SECTIONS)}, n_series)"
            )
    sections = {}
    for name in POWERTRAIN_SECTIONS:
        section = content.get(name) or {}
        if not isinstance(section, dict):
            raise InputError(f"{source}: section {name!r} must map parameter names to values")
        sections[name] = section
    n_series = content.get("n_series", 1)
    if not isinstance(n_series, int) or isinstance(n_series, bool) or n_series < 1:
        raise InputError(f"{source}: n_series must be a positive integer, got {n_series!r}")
    where = source if path is not None else "defaults"
    return powertrain.PowertrainParams(
        battery=physical.check(
            build_params(bat.BatteryParams, sections["battery"], f"{source} [battery]"), where
        )
        if with_battery
        else None,
        esc=physical.check(build_params(esc.ESCParams, sections["esc"], f"{source} [esc]"), where),
        motor=physical.check(
            build_params(motor.MotorParams, sections["motor"], f"{source} [motor]"), where
        ),
        propeller=physical.check(
            build_params(propeller.PropellerParams, sections["propeller"], f"{source} [propeller]"),
            where,
        ),
        n_series=n_series,
    )


@simulate_app.command("powertrain")
@handles_input_errors
def simulate_powertrain(
    duty: float = typer.Option(
        ..., help="Throttle: modulation index of the sine references, 0..1."
    ),
    t_end: float = typer.Option(..., help="Simulated time (s), from rest."),
    out: Path = typer.Option(..., help="Trajectory CSV to write."),
    voltage: float | None = typer.Option(None, help="Fixed supply voltage (V)."),
    battery: bool = typer.Option(
        False, "--battery", help="Supply from the battery model (n_series cells in series)."
    ),
    mode: str = typer.Option("averaged", help="switching | averaged | dq (rotor-frame average)."),
    dt: float | None = typer.Option(
        None,
        help="Output step (s); in switching mode also the integration step, at most a tenth "
        "of the carrier period (default 1/(20 f_st)); otherwise default 1e-4.",
    ),
    params: Path | None = typer.Option(
        None, help="YAML file: sections motor, esc, propeller, battery; top-level n_series."
    ),
    plot: Path | None = typer.Option(None, help="PNG of speed, currents, voltages, supply."),
    force: bool = typer.Option(False, help="Overwrite existing outputs."),
) -> None:
    """ESC + motor + propeller from a fixed supply or the battery; write the trajectory CSV."""
    from uavuq_bayes import io
    from uavuq_bayes.physics import esc
    from uavuq_bayes.physics import powertrain as pt

    if (voltage is None) == (not battery):
        raise InputError("give exactly one of --voltage V or --battery")
    _positive_finite("--voltage", voltage)
    if not 0.0 <= duty <= 1.0:
        raise InputError(f"--duty must lie in [0, 1], got {duty:g}")
    _positive_finite("--t-end", t_end)
    if mode not in pt.MODES:
        raise InputError(f"--mode must be one of {', '.join(pt.MODES)}, got {mode!r}")
    with io.Outputs(force) as outputs:
        outputs.add(out, "--out")
        if plot is not None:
            outputs.add(plot, "--plot")
        the_params = read_powertrain_params(params, with_battery=battery)
        dt_max = esc.max_switching_dt(the_params.esc)
        if dt is None:
            dt = dt_max / 2.0 if mode == "switching" else 1e-4
        if not (math.isfinite(dt) and 0 < dt <= t_end):
            raise InputError(f"--dt must be positive and at most --t-end, got {dt:g}")
        if mode == "switching" and dt > dt_max:
            raise InputError(
                f"--dt {dt:g} s is too large for --mode switching: at most {dt_max:g} s "
                f"(a tenth of the {float(the_params.esc.f_st):g} Hz carrier period)"
            )
        _check_rows(t_end, dt)

        import numpy as np
        import pandas as pd

        result = pt.simulate_powertrain(
            the_params,
            duty,
            t_end,
            dt_save=dt,
            mode=mode,
            supply_voltage=voltage,
            dt=dt if mode == "switching" else None,
            max_steps=max(100_000, int(100_000 * t_end)),
        )
        result.pop("state")
        frame = pd.DataFrame({k: np.asarray(v) for k, v in result.items()})
        if not np.isfinite(frame.to_numpy()).all():
            raise InputError(
                f"the {mode} integration did not reach --t-end {t_end:g} s within its step "
                "limit; use --mode dq for long runs"
            )
        outputs.write(out, lambda tmp: frame.to_csv(tmp, index=False, float_format="%.9g"))
        if plot is not None:
            from uavuq_bayes.report.figures_esc import plot_powertrain_trajectory

            outputs.write(plot, lambda tmp: plot_powertrain_trajectory(frame, tmp))
    typer.echo(
        f"wrote {out} ({len(frame)} rows, final speed {frame['speed_rad_s'].iat[-1]:.2f} rad/s)"
    )
    if plot is not None:
        typer.echo(f"wrote {plot}")


uncertainty_app = typer.Typer(
    help="The uncertainty registry (paper Figures 1-3).", no_args_is_help=True
)
app.add_typer(uncertainty_app, name="uncertainty")


@uncertainty_app.command("list")
def uncertainty_list() -> None:
    """Print every registered uncertain quantity: category, space, prior, where it enters."""
    from uavuq_bayes.uncertainty.taxonomy import table

    typer.echo(table())


@app.command("run")
@handles_input_errors
def run(
    workflow: Path = typer.Argument(..., help="Workflow YAML (see workflows/)."),
    out: Path = typer.Option(..., help="Result directory."),
    force: bool = typer.Option(False, help="Rerun every step, overwriting the results in --out."),
) -> None:
    """Run a YAML workflow: its steps' files, workflow.resolved.yaml and manifest.json in --out.

    Re-running into the same --out skips the steps whose settings and inputs are unchanged.
    Exits 3 when a calibration step's diagnostics gate failed (its results are still written).
    """
    from uavuq_bayes import io, parallel

    io.check_output_folder(out, "--out")
    # Before JAX starts: fit chains in parallel, and batches spread over the cores.
    parallel.use_host_devices(max(_most_chains(workflow), os.cpu_count() or 1))
    from uavuq_bayes.progress import reporter
    from uavuq_bayes.workflow import run_workflow

    report = reporter()

    def log(message: str) -> None:
        report.finish()  # a step's line starts on its own, below the last progress line
        typer.echo(message, err=True)

    try:
        manifest = run_workflow(workflow, out, force=force, log=log, progress=report)
    finally:
        report.finish()
    skipped = sum(bool(s.get("skipped")) for s in manifest["steps"])
    typer.echo(
        f"wrote {out} ({len(manifest['steps'])} steps, {skipped} unchanged and skipped, "
        f"{manifest['wall_s']:.1f} s)"
    )
    if manifest["gate_passed"] is False:
        typer.echo(f"uavuq: diagnostics gate failed: see {out / 'gate.json'}", err=True)
        raise typer.Exit(EXIT_GATE_FAILED)


def _most_chains(path: Path) -> int:
    """The most NUTS chains a fit step of the workflow at ``path`` asks for (1 if none, or
    if the file cannot be read: run_workflow then reports why)."""
    import yaml

    try:
        steps = yaml.safe_load(path.read_text()).get("steps", [])
        chains = [int(s.get("chains", 4)) for s in steps if s.get("step") == "fit"]
    except Exception:  # noqa: BLE001 - the workflow loader names the problem
        return 1
    return max(chains, default=1)


@app.command("fit")
@handles_input_errors
def fit(
    component: str = typer.Argument(..., help="battery | motor | powertrain"),
    data: list[Path] = typer.Option(..., help="Characterisation data file (repeat for several)."),
    out: Path = typer.Option(..., help="Posterior InferenceData to write (NetCDF)."),
    params: Path | None = typer.Option(
        None,
        help="YAML of cell/motor parameters to hold fixed (section 'battery:'/'motor:' or top "
        "level); the rest keep their defaults or are calibrated.",
    ),
    prior: list[Path] = typer.Option(
        [],
        help="powertrain only: a battery or motor posterior (NetCDF) as the prior of the "
        "variables it shares (repeat for both).",
    ),
    chains: int = typer.Option(4, help="NUTS chains (run in parallel on the available cores)."),
    warmup: int = typer.Option(1000, help="Warm-up iterations per chain."),
    draws: int = typer.Option(1000, help="Posterior draws per chain."),
    seed: int = typer.Option(0, help="Random seed."),
    ocv: bool = typer.Option(
        False,
        "--ocv",
        help="Battery: calibrate the cell's open-circuit voltage too (a new cell; needs a "
        "low-rate test among --data, which alone makes it a new cell).",
    ),
    force: bool = typer.Option(False, help="Overwrite an existing --out."),
) -> None:
    """Calibrate a component to data by NUTS; exit 3 if the diagnostics gate fails.

    A battery fit whose --data hold a low-rate (OCV, 9 h or longer) test is a new cell: the
    OCV curve from that test, then NUTS on the other tests (constant-current discharges,
    pulse trains with rests) with the OCV stage's posterior as prior.
    """
    from uavuq_bayes import io, parallel
    from uavuq_bayes.progress import reporter

    if params is not None and not params.is_file():
        raise InputError(f"--params {params}: parameter file not found")
    with io.Outputs(force) as outputs:
        outputs.add(out, "--out")
        parallel.use_host_devices(chains)
        from uavuq_bayes.inference.calibrate import calibrate

        report = reporter()
        result = {}

        def run_fit(tmp):
            idata, result["gate"] = calibrate(
                component, data, tmp, params=params, priors=prior, chains=chains,
                warmup=warmup, draws=draws, seed=seed, force=True, ocv=ocv, progress=report,
            )  # fmt: skip
            result["new_cell"] = idata.attrs.get("model") == "new cell"
            report("writing", 0, 0)

        try:
            outputs.write(out, run_fit)
        finally:
            report.finish()
    gate = result["gate"]
    typer.echo(f"wrote {out}; {gate.message()}")
    if result["new_cell"]:
        _say_what_the_data_taught(out)
    if not gate.passed:
        raise typer.Exit(EXIT_GATE_FAILED)


def _say_what_the_data_taught(path: Path) -> None:
    """Per parameter of a new cell's fit, its prior-to-posterior contraction; those the tests
    did not inform named on stderr."""
    from uavuq_bayes.report.calibration import Informed
    from uavuq_bayes.report.summary import read_fit

    parameters = read_fit(path, {}).parameters
    for p in parameters:
        typer.echo(f"  {p.name}: {p.posterior_mean:.5g} +- {p.posterior_sd:.2g} {p.unit}, "
                   f"contraction {p.contraction:.2f} ({p.informed.value})")  # fmt: skip
    blind = [p.name for p in parameters if p.informed is Informed.NOT_INFORMED]
    if blind:
        note(f"not informed by these tests (the posterior is the prior): {', '.join(blind)}")


@app.command("report")
@handles_input_errors
def report(
    run_dir: Path = typer.Argument(..., help="A run directory written by `uavuq run`."),
) -> None:
    """Re-execute the report notebooks on RUN_DIR and rebuild RUN_DIR/report.html."""
    from uavuq_bayes import extras

    extras.REPORT.check("uavuq report")
    from uavuq_bayes.report.notebooks import build_report

    path = build_report(run_dir, log=lambda message: typer.echo(message, err=True))
    typer.echo(f"wrote {path}")


assess_app = typer.Typer(help="Assess health monitoring on synthetic faults.", no_args_is_help=True)
app.add_typer(assess_app, name="assess")


@assess_app.command("faults")
@handles_input_errors
def assess_faults(
    posterior: list[Path] = typer.Option(
        ..., help="Posterior NetCDF from `uavuq fit battery` / `uavuq fit motor` (repeat)."
    ),
    out: Path = typer.Option(..., help="Result directory."),
    config: Path | None = typer.Option(
        None, help="Campaign YAML (e.g. workflows/fault_assessment.yaml); default: a short one."
    ),
    seed: int = typer.Option(0, help="Random seed: the same seed gives the same numbers."),
    force: bool = typer.Option(False, help="Overwrite the results in --out."),
) -> None:
    """Fault type x magnitude x onset campaign: detection.csv, ROC and confusion PNGs in --out."""
    from uavuq_bayes import io
    from uavuq_bayes.health.diagnosis import assess_faults as run_assessment

    io.check_output_folder(out, "--out")
    result = run_assessment(
        posterior, out, config=config, seed=seed, force=force,
        log=lambda message: typer.echo(message, err=True),
    )  # fmt: skip
    far = result["summary"]["false_alarm_rate"]
    typer.echo(
        f"wrote {out / 'detection.csv'} (healthy false-alarm rate {far['measured_on_test']:.3f}, "
        f"target {far['target_per_run']:g}; {result['summary']['wall_s']:.0f} s)"
    )


forecast_app = typer.Typer(help="Forecast end of discharge from a posterior.", no_args_is_help=True)
app.add_typer(forecast_app, name="forecast")


@forecast_app.command("eod")
@handles_input_errors
def forecast_eod(
    posterior: Path = typer.Option(
        ..., help="Posterior NetCDF with q_mobile, R_o, sigma_v, sigma_q_sp, sigma_q_bp."
    ),
    profile: Path = typer.Option(
        ..., help="Mission CSV: time_s, power_w|current_a[, phase]; the last row ends it."
    ),
    out: Path = typer.Option(
        ..., help="Forecast NetCDF; the summary is written beside it as .csv."
    ),
    observed: Path | None = typer.Option(
        None, help="Flight log so far (time_s, current_a, voltage_v)."
    ),
    t_pred: float | None = typer.Option(
        None, help="Prediction time (s) within --observed; default its end."
    ),
    samples: int = typer.Option(2000, help="Number of forecast samples."),
    seed: int = typer.Option(0, help="Random seed: the same seed gives the same numbers."),
    plot: Path | None = typer.Option(
        None, help="PNG fan chart of voltage with the EOD distribution."
    ),
    force: bool = typer.Option(False, help="Overwrite existing outputs."),
) -> None:
    """EOD and remaining-flight-time samples: posterior x process noise x future load.

    The cell is the one of the fit (its fixed parameters are recorded in --posterior). A sample
    still flying when the profile ends keeps drawing the last row's load until its EOD; the
    summary says how likely the profile is completed and what is left at its end.
    """
    from uavuq_bayes import io, parallel
    from uavuq_bayes.progress import reporter

    if t_pred is not None and observed is None:
        raise InputError(
            "--t-pred needs --observed: the state at t_pred is filtered from the flight so far"
        )
    if t_pred is not None and not math.isfinite(t_pred):
        raise InputError(f"--t-pred must be finite, got {t_pred:g}")
    if samples < 1:
        raise InputError(f"--samples must be positive, got {samples}")
    with io.Outputs(force) as outputs:
        outputs.add(out, "--out")
        from uavuq_bayes.health.prognosis import summary_path

        outputs.add(summary_path(out), "the summary CSV beside --out")
        if plot is not None:
            outputs.add(plot, "--plot")
        from uavuq_bayes.load_models import read_mission

        mission = read_mission(profile)
        from uavuq_bayes.health import posterior_forecast, prognosis

        prognosis.check_sample_count(mission, samples)
        parallel.use_host_devices()  # before JAX computes: the samples spread over the cores
        import jax

        from uavuq_bayes.health.state_estimation import read_flight

        report = reporter()
        try:
            flight = read_flight(observed) if observed is not None else None
            ds, cell, _, _ = posterior_forecast.forecast_from_posterior(
                posterior, mission, samples, jax.random.key(seed), profile=profile,
                flight=flight, flight_source=observed or "", t_pred=t_pred, progress=report,
            )  # fmt: skip
            ds.attrs["seed"] = seed
            report("writing", 0, 0)
            nc, csv = prognosis.write_forecast(ds, out, outputs=outputs)
            if plot is not None:
                from uavuq_bayes.report.figures_prognosis import plot_forecast_fan

                outputs.write(plot, lambda tmp: plot_forecast_fan(ds, tmp, v_eod=cell.V_EOD))
        finally:
            report.finish()
    if ds.attrs["n_without_eod"]:
        note(
            f"{ds.attrs['n_without_eod']} of {samples} samples did not reach EOD by "
            f"{ds.attrs['t_max_s']:.0f} s (the search limit); their eod_s is inf"
        )
    rows = {r["quantity"]: r for r in prognosis.summary(ds)}
    row = rows.get("remaining_s", rows["eod_s"])
    typer.echo(
        f"wrote {nc} and {csv}: {row['quantity']} median {row['median']:.0f} s "
        f"[{row['q05']:.0f}, {row['q95']:.0f}], P(mission completed) = {ds.attrs['p_complete']:.3f}"
    )
    if plot is not None:
        typer.echo(f"wrote {plot}")


def use_compilation_cache() -> Path | None:
    """Keep JAX's compiled programs between runs, so a second ``uavuq fit`` or ``uavuq run``
    skips most of its compilation: ``$XDG_CACHE_HOME/uavuq_bayes/jax`` (``~/.cache/...``), unless
    ``JAX_COMPILATION_CACHE_DIR`` names another folder. Nothing is cached where that folder
    cannot be written."""
    if "JAX_COMPILATION_CACHE_DIR" in os.environ:
        return Path(os.environ["JAX_COMPILATION_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    folder = Path(base) / "uavuq_bayes" / "jax"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    if not os.access(folder, os.W_OK):
        return None
    import jax

    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    return folder


def main() -> None:  # pragma: no cover - entry point
    use_compilation_cache()
    sys.exit(app())


if __name__ == "__main__":  # pragma: no cover - python -m uavuq_bayes.cli
    main()
