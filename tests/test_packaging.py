"""A regular (non-editable) install from a wheel finds its DBCs, profiles, vehicles and bundled traces."""

import site
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_wheel_install_finds_packaged_files(tmp_path):
    dist = tmp_path / "dist"
    subprocess.run([sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", str(dist), str(ROOT)],
                   check=True, capture_output=True, text=True)
    (wheel,) = dist.glob("*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    for needed in ("mufric_ecu/data/dbc/mufric.dbc", "mufric_ecu/data/dbc/LICENSE-opendbc",
                   "mufric_ecu/config/profiles/ford_fusion_2017.yaml", "mufric_ecu/config/vehicles/bmw_320i.yaml",
                   "mufric_ecu/data/fixtures/real/ford_fusion_2017/acc_on_going_at_50km_per_hour.candump.gz",
                   "mufric_ecu/data/fixtures/real/ford_fusion_2017/LICENSE", "mufric_ecu/benchmarks/step_ref.c",
                   "mufric_ecu/vm/harness.py", "mufric_ecu/data/dbc/mufric_tire.dbc",
                   "mufric_ecu/data/vss/mufric.vspec", "mufric_ecu/data/fixtures/sim/demo_drive.log.gz",
                   "mufric_ecu/data/fixtures/sim/demo_drive.truth.npz"):
        assert needed in names, needed
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    py = env_dir / "bin" / "python"
    # The dependencies come from the interpreter running the tests (a virtual environment or the system's):
    # its site directories are appended to the new environment's path by a .pth file. Lines of a .pth
    # file are not processed as site directories, so the editable install's finder is not loaded there.
    (site_dir,) = (env_dir / "lib").glob("python*/site-packages")
    (site_dir / "outer.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", "--force-reinstall", str(wheel)], check=True)
    # Run from an unrelated directory so that nothing resolves against the repository
    code = ("import mufric_ecu, sys; from mufric_ecu.cli.main import main; "
            "print(mufric_ecu.__file__); sys.exit(main(['demo', '--part', '1', '--seconds', '2', '--no-plot']))")
    r = subprocess.run([str(py), "-c", code], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert str(env_dir) in r.stdout.splitlines()[0]
    assert "summary against the truth" in r.stdout  # the bundled drive and its truth were found
    r = subprocess.run([str(env_dir / "bin" / "mufric-ecu"), "busload"], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0 and "MUFRIC_IN" in r.stdout
