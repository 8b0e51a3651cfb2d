"""A plain, non-editable install works away from the checkout: the wheel of this checkout,
installed into a fresh virtual environment, runs a workflow with a fit and a report step from
a folder outside the checkout and writes ``report.html`` (everything it reads at run time,
notebooks included, ships inside the wheel)."""

import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

from tests.posteriors import TINY_BATTERY_FIT, tiny_battery_file

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data"


def _run(args, **kw):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, **kw)


def test_the_wheel_in_a_fresh_venv_runs_a_fit_and_report_workflow_outside_the_checkout(tmp_path):
    # No build isolation and no dependencies: the wheel is built with this environment's
    # backend, offline, from a copy of the sources (a build writes beside them).
    source = tmp_path / "source"
    shutil.copytree(ROOT / "src", source / "src",
                    ignore=shutil.ignore_patterns("*.egg-info", "__pycache__"))  # fmt: skip
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, source / name)
    wheels = tmp_path / "wheels"
    built = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                  "--quiet", "--wheel-dir", wheels, source], cwd=tmp_path)  # fmt: skip
    assert built.returncode == 0, built.stderr
    (wheel,) = wheels.glob("uavuq_bayes-*.whl")

    venv = tmp_path / "venv"
    assert _run([sys.executable, "-m", "venv", "--without-pip", venv]).returncode == 0
    python = venv / "bin" / "python"
    site = Path(_run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"])
                .stdout.strip())  # fmt: skip
    # The dependencies from this environment, as plain path lines: a path added this way has
    # its own .pth files (this environment's editable install) left unprocessed.
    here = sysconfig.get_paths()
    (site / "_dependencies.pth").write_text(
        "\n".join(dict.fromkeys([here["purelib"], here["platlib"]])) + "\n"
    )
    installed = _run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps",
                      "--quiet", wheel])  # fmt: skip
    assert installed.returncode == 0, installed.stderr

    work = tmp_path / "elsewhere"
    work.mkdir()
    # The suite's small fit with one chain: a lone chain runs without pmap, so its programs
    # are those of the suite's in-process fits, which the session's cache holds.
    data = tiny_battery_file(work / "data")
    (work / "wf.yaml").write_text(textwrap.dedent(f"""\
        name: wheel_check
        steps:
          - {{step: fit, id: battery, component: battery, data: [{data}], chains: 1,
              warmup: {TINY_BATTERY_FIT["warmup"]}, draws: {TINY_BATTERY_FIT["draws"]}}}
          - {{step: report}}
        """))  # fmt: skip
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    # Installed dependencies bring data files too (nbconvert's HTML templates): those of this
    # environment, where the .pth line brings only its modules.
    env["JUPYTER_PATH"] = str(Path(sys.prefix) / "share" / "jupyter")
    ran = _run([venv / "bin" / "uavuq", "run", "wf.yaml", "--out", "run"], cwd=work, env=env,
               timeout=1800)  # fmt: skip
    # 60 draws of one chain cannot pass the gate: exit 3, results written.
    assert ran.returncode == 3, ran.stderr[-3000:]
    assert (work / "run" / "battery_posterior.nc").is_file()
    assert (work / "run" / "report.html").stat().st_size > 10_000

    where = _run([python, "-c", "import uavuq_bayes; print(uavuq_bayes.__file__)"], cwd=work,
                 env=env)  # fmt: skip
    module = Path(where.stdout.strip()).resolve()
    assert venv.resolve() in module.parents, module
    assert ROOT not in module.parents
