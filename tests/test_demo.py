"""The demo's folder: an earlier demo's outputs are replaced, nothing of the user's is."""
import json

import pytest

from pipeline.demo import MADE_BY, prepare_demo_folder
from pipeline.recording import RecordingError


def _earlier_demo(folder):
    folder.mkdir()
    (folder / "manifest.json").write_text(json.dumps({"format": "arches-recording", "made_by": MADE_BY}))
    # With what a kill leaves: the .tmp files, the .rrd's .partial, report's figures.tmp/.
    for name in ("bed-000.mcap", "bed-001.progress.jsonl", "report.md", "demo.rrd", "tables/taps.parquet",
                 "tables/runs.parquet.tmp", "figures/fig3_z_phi.png", ".arches.lock", "manifest.json.tmp",
                 "report.md.tmp", "demo.rrd.partial", "figures.tmp/fig5_arch_sizes.png"):
        (folder / name).parent.mkdir(exist_ok=True)
        (folder / name).write_bytes(b"demo output")


def test_an_earlier_demo_is_replaced(tmp_path):
    folder = tmp_path / "demo"
    _earlier_demo(folder)
    prepare_demo_folder(folder)
    assert folder.is_dir() and not any(folder.iterdir())


@pytest.mark.parametrize("mine", ["notes.txt", "my_analysis/a.py", "tables/my_fit.csv", "figures/my_plot.png",
                                  # names like the demo's own: they went with them
                                  "supports.rrd", "tables/my_fit.parquet", "figures/fig_mine.png"])
def test_files_the_demo_did_not_write_are_refused_and_kept(tmp_path, mine):
    # Once, a demo run again removed the whole folder, whatever the user had put in it.
    folder = tmp_path / "demo"
    _earlier_demo(folder)
    (folder / mine).parent.mkdir(exist_ok=True)
    (folder / mine).write_text("years of work")
    before = sorted(p.relative_to(folder) for p in folder.rglob("*"))
    named = mine if mine.split("/")[0] in ("tables", "figures") else mine.split("/")[0]  # the folder, when it is one
    with pytest.raises(RecordingError, match=f"holds {named}, which arches demo did not write"):
        prepare_demo_folder(folder)
    assert sorted(p.relative_to(folder) for p in folder.rglob("*")) == before
    assert (folder / mine).read_text() == "years of work"


def test_a_folder_of_the_users_is_refused(tmp_path):
    folder = tmp_path / "demo"
    folder.mkdir()
    (folder / "thesis.tex").write_text("years of work")
    with pytest.raises(RecordingError, match="was not written by arches demo"):
        prepare_demo_folder(folder)
    assert (folder / "thesis.tex").read_text() == "years of work"


def test_a_resumed_demo_is_still_the_demos(tmp_path):
    # The demo's Ctrl-C line says to resume it with record --resume, which wrote a manifest without
    # made_by: the next demo then refused the folder as not its own.
    from pipeline import experiment as E
    from pipeline import recording
    from pipeline.protocols import Experiment, Protocol
    from sim import Scene

    scene = Scene(n_particles=16, box_width=5.0, fill_height=20.0)
    tiny = Experiment(scene, Protocol(kind="deposit", beds=2, constant_gammas=()), "tiny")
    E.run_experiment(tiny, tmp_path / "demo", report=lambda line: None, manifest_extra={"made_by": MADE_BY})
    manifest = json.loads((tmp_path / "demo" / "manifest.json").read_text())
    manifest["beds"][1]["status"], manifest["status"] = "pending", "running"
    (tmp_path / "demo" / "manifest.json").write_text(json.dumps(manifest))
    E.run_experiment(tiny, tmp_path / "demo", resume=True, report=lambda line: None)
    assert recording.manifest_of(tmp_path / "demo")["made_by"] == MADE_BY
    prepare_demo_folder(tmp_path / "demo")
    assert not any((tmp_path / "demo").iterdir())
