"""`arches report` makes every figure and report.md from the tables alone."""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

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
    assert "Not finished" not in (folder / "report.md").read_text() and "no static criteria" not in out.stdout
    # Tables replayed without the static criteria: Fig. 7 shows the dynamic supports only, and says so.
    assert _cli("replay", str(folder), "--no-static", "--force").returncode == 0
    assert _cli("report", str(folder), "--force").returncode == 0
    assert "the tables hold no static criteria" in (folder / "report.md").read_text()


def test_report_refuses_what_it_cannot_plot_and_keeps_what_exists(tmp_path):
    import pandas as pd

    folder = tmp_path / "small-64"
    shutil.copytree(DATA, folder)
    assert _cli("replay", str(folder)).returncode == 0
    assert _cli("report", str(folder)).returncode == 0
    (folder / "report.md").write_text("my notes")
    again = _cli("report", str(folder))
    assert again.returncode == 2 and "use --force" in again.stderr and (folder / "report.md").read_text() == "my notes"
    # No arch of two to four disks at all (a small or loose bed): Fig. 6 has no spans to bin.
    arches = folder / "tables" / "arches.parquet"
    table = pd.read_parquet(arches)
    table[~table["size"].isin([2, 3, 4])].to_parquet(arches)
    out = _cli("report", str(folder), "--force")
    assert out.returncode == 0, out.stderr
    assert (folder / "figures" / "fig6_spans.png").stat().st_size > 5_000
    arches.write_bytes(b"PAR1 cut short")
    out = _cli("report", str(folder), "--force")
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and "cannot be read" in out.stderr
    assert _cli("replay", str(folder), "--force").returncode == 0  # the tables back, then cut down to the deposits
    taps = pd.read_parquet(folder / "tables" / "taps.parquet")
    taps[taps["branch"] == "deposit"].to_parquet(folder / "tables" / "taps.parquet")
    out = _cli("report", str(folder), "--force")
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and "holds deposits only" in out.stderr
    assert _cli("replay", str(folder), "--force").returncode == 0
    taps = pd.read_parquet(folder / "tables" / "taps.parquet")
    taps.astype({"phase": "category"}).to_parquet(folder / "tables" / "taps.parquet")  # pandas' categories pass
    out = _cli("report", str(folder), "--force")
    assert out.returncode == 0, out.stderr
    taps.astype({"gamma": str}).to_parquet(folder / "tables" / "taps.parquet")  # was a traceback in Fig. 3
    out = _cli("report", str(folder), "--force")
    assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
    assert "is not an arches taps table (column 'gamma' holds large_string, not numbers)" in out.stderr


def test_a_constant_runs_starting_copy_is_left_out_and_the_report_says_which_taps_it_used(tmp_path):
    # A single constant-run log has no reversible branch: Figs. 3 and 4 fell back on every tap,
    # the starting copy of the parent's tap included, so its peak (0.1719 in the demo's bed 3)
    # disagreed with the line for the same Gamma (0.1812), and the figure said "reversible".
    import pandas as pd

    folder = tmp_path / "small-64"
    shutil.copytree(DATA, folder)
    assert _cli("replay", str(folder)).returncode == 0
    path = folder / "tables" / "taps.parquet"
    taps = pd.read_parquet(path)
    taps.loc[taps["tap"] == 1, "phase"] = "start"  # as a constant run's tap 0 is
    taps.to_parquet(path)
    assert _cli("report", str(folder)).returncode == 0
    text = (folder / "report.md").read_text()
    kept = taps[(taps["branch"] != "deposit") & (taps["phase"] != "start")]
    assert len(kept) == 2 and "1 of them the constant runs' starting configurations" in text
    assert f"all taps, there being no reversible branch: peak at Gamma 1, {kept['arches_per_disk'].mean():.4f}" in text
    assert "Gamma 1 (2 configurations)" in text and f"arches per disk {kept['arches_per_disk'].mean():.4f}" in text


def test_the_reports_means_and_standard_errors_by_hand():
    import math

    import numpy as np
    import pandas as pd

    from pipeline.report import _by_gamma, _n_of_s

    # Three configurations of 10 disks: arches of sizes 2, 2, 3; one of size 2; none at all.
    configs = pd.DataFrame({"run": ["r"] * 3, "bed": [0] * 3, "tap": [1, 2, 3]})
    arches = pd.DataFrame({"run": ["r"] * 5, "bed": [0] * 5, "tap": [1, 1, 1, 2, 1],
                           "criterion": ["dynamic"] * 4 + ["random"], "size": [2, 2, 3, 2, 4]})
    mean, err = _n_of_s(arches, configs, 10, "dynamic")
    # n(1), the disks in no arch: 10 - 7, 10 - 2 and 10; n(2): 2, 1, 0; n(3): 1, 0, 0.
    assert mean[1:4].tolist() == pytest.approx([(3 + 8 + 10) / 3, 1.0, 1 / 3])
    assert err[1] == pytest.approx(np.std([3, 8, 10], ddof=1) / math.sqrt(3))
    assert err[2] == pytest.approx(1.0 / math.sqrt(3)) and mean[4] == 0  # the size-4 arch is "random"'s
    taps = pd.DataFrame({"gamma": [1.0, 1.0, 1.0, 2.0], "phi": [1.0, 2.0, 3.0, 5.0]})
    g = _by_gamma(taps, "phi")
    assert g.loc[1.0, "mean"] == 2.0 and g.loc[1.0, "err"] == pytest.approx(1 / math.sqrt(3))
    assert g.loc[2.0, "mean"] == 5.0 and g.loc[2.0, "err"] == 0.0  # one configuration: no spread to show


def test_a_report_that_fails_leaves_no_half_set(tmp_path, monkeypatch):
    # Once, a report stopped by a full disk (or Ctrl-C) left figures/ half written and no
    # report.md, and the next report was refused without --force.
    import matplotlib.figure

    from pipeline.report import make_report
    from pipeline.tables import recording_tables, write_tables

    folder = tmp_path / "small-64"
    shutil.copytree(DATA, folder)
    write_tables(folder, recording_tables(folder))
    real, calls = matplotlib.figure.Figure.savefig, []

    def full_disk_on_the_third(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise OSError(28, "No space left on device")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", full_disk_on_the_third)
    with pytest.raises(OSError, match="No space"):
        make_report(folder)
    assert sorted(p.name for p in folder.iterdir()) == sorted(p.name for p in DATA.iterdir()) + ["tables"]
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", real)
    paths = make_report(folder)  # no --force needed: nothing was left
    assert [p.name for p in paths] == [*FIGURES, "report.md"] and all(p.exists() for p in paths)
    # --force replaces the report's own figures, not a file of the user's beside them.
    (folder / "figures" / "my_plot.png").write_text("mine")
    make_report(folder, force=True)
    assert (folder / "figures" / "my_plot.png").read_text() == "mine"
    assert sorted(p.name for p in folder.iterdir()) == sorted([p.name for p in DATA.iterdir()] + [
        "figures", "report.md", "tables"])
