"""`arches report` makes every figure and report.md from the tables alone."""
import shutil
import subprocess
import sys
from pathlib import Path

from pipeline.report import FIGURES

DATA = Path(__file__).parent / "data" / "small-64"


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "pipeline.cli", *args], capture_output=True, text=True, timeout=600)


def test_report_on_the_committed_log_makes_every_figure(tmp_path):
    folder = tmp_path / "small-64"
    shutil.copytree(DATA, folder)
    missing = _cli("report", str(folder))
    assert missing.returncode == 2 and "run `arches replay" in missing.stderr and missing.stderr.count("\n") == 1
    assert _cli("replay", str(folder)).returncode == 0
    out = _cli("report", str(folder))
    assert out.returncode == 0, out.stderr
    for name in FIGURES:
        path = folder / "figures" / name
        assert path.stat().st_size > 5_000 and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"figures/{name}" in (folder / "report.md").read_text()
    assert "Gamma 1 (3 configurations)" in (folder / "report.md").read_text()
