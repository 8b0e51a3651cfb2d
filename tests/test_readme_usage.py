"""The README's Usage block runs as written, line by line, on the shipped files.

Each line runs in a fresh folder holding the repository's ``data/`` and ``workflows/`` (so the
relative paths are the README's), in order, in this process. The lines that take a minute or
more as written get small settings added (:data:`OVERRIDES`): short NUTS chains, whose
diagnostics gate may then fail (exit 3, results written: the run is what is checked here, not
the gate of a deliberately short fit), fewer forecast samples and a small fault campaign. The
fits' data files are the shipped ones cut to the suite's small problems (:data:`CUT`, the first
400 s of a discharge and 150 ms of a spin-up, as ``tests/posteriors.py`` cuts them), under their
own names: the motor fit is then the suite's small motor fit, whose programs are compiled once
per session. The full files' fits are ``make demo``'s and the benchmarks'.
"""

import shlex
from pathlib import Path

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from tests.health.test_diagnosis import TINY
from tests.posteriors import TINY_MOTOR_FIT
from uavuq_bayes.cli import app

ROOT = Path(__file__).resolve().parents[1]

# The suite's tiny campaign (1 s warm-up, 5 s monitored; 22 healthy calibration runs, what a
# threshold at 10 % false alarms with 90 % confidence needs), whose programs the other
# campaigns of the suite compile too.
SMALL_CAMPAIGN = yaml.safe_dump(TINY)
SHORT_FIT = ["--chains", "2", "--warmup", "50", "--draws", "50"]
OVERRIDES = {
    ("fit", "battery"): SHORT_FIT,
    ("fit", "motor"): [f"--{k}={v}" for k, v in TINY_MOTOR_FIT.items()],
    ("forecast", "eod"): ["--samples", "200"],
    ("assess", "faults"): ["--config", "small_campaign.yaml"],
}
GATE_MAY_FAIL = {("fit", "battery"), ("fit", "motor")}
# Rows kept of the fits' data files (row 0 at t = 0): 400 s at 1 Hz, 150 ms at 1 kHz.
CUT = {"battery_cc_2a.csv": 400, "battery_step.csv": 400,
       "motor_spinup_a_d050.csv": 151, "motor_spinup_a_d090.csv": 151}  # fmt: skip


def usage_lines() -> list[str]:
    """The commands of the first bash block under README's "## Usage"."""
    text = (ROOT / "README.md").read_text()
    section = text.split("\n## Usage", 1)[1].split("\n## ", 1)[0]
    block = section.split("```bash\n", 1)[1].split("```", 1)[0]
    return [line for line in block.splitlines() if line.strip() and not line.startswith("#")]


def test_the_usage_block_holds_only_uavuq_commands_on_shipped_files():
    lines = usage_lines()
    assert len(lines) >= 8 and all(line.startswith("uavuq ") for line in lines)
    written = set()
    for line in lines:
        args = shlex.split(line)
        for flag, value in zip(args, args[1:], strict=False):
            if flag in ("--data", "--profile", "--params", "--load", "--posterior"):
                assert (ROOT / value).is_file() or value in written or ":" in value, line
            if flag in ("--out", "--plot"):
                written.add(value)


def test_every_usage_line_runs_as_written(tmp_path, monkeypatch):
    (tmp_path / "workflows").symlink_to(ROOT / "workflows")
    data = tmp_path / "data"
    data.mkdir()
    for path in (ROOT / "data").iterdir():
        if path.name in CUT:
            frame = pd.read_csv(path)
            frame.head(CUT[path.name]).to_csv(data / path.name, index=False)
        else:
            (data / path.name).symlink_to(path)
    (tmp_path / "small_campaign.yaml").write_text(SMALL_CAMPAIGN)
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    for line in usage_lines():
        args = shlex.split(line)[1:]
        args += OVERRIDES.get(tuple(args[:2]), [])
        result = runner.invoke(app, args)
        allowed = (0, 3) if tuple(args[:2]) in GATE_MAY_FAIL else (0,)
        assert result.exit_code in allowed, f"{line}\n{result.output}"
        for flag, value in zip(args, args[1:], strict=False):
            if flag in ("--out", "--plot"):
                assert (tmp_path / value).exists(), f"{line}: {value} not written"


@pytest.mark.parametrize("line", ["uavuq --version", "uavuq --help"])
def test_first_steps_answer(line):
    result = CliRunner().invoke(app, shlex.split(line)[1:])
    assert result.exit_code == 0 and result.output.strip()
