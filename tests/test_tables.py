"""Parquet tables: pinned schemas, arches consistent with particles, spans, static criteria."""
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.dataset as ds
import pytest

from pipeline import tables as T
from tracker import arches as A
from tracker.contacts import contact_set
from tracker.events import LEFT_WALL, UNDEFINED as U, WALL as W
from tracker.static import agreement, stabilizing_pairs, static_supports

DATA = Path(__file__).parent / "data" / "small-64"

PINNED = {
    "runs": ["run", "bed", "seed", "kind", "n_particles", "box_width", "diameter", "mass", "gravity", "mu", "k_n",
             "gamma_n", "k_s", "gamma_s", "dt", "program_version", "tilt_degrees", "rotation", "dashpot_velocity",
             "omega", "start_log", "start_tap"],
    "taps": ["run", "bed", "tap", "phase", "cycle", "branch", "gamma", "amplitude", "settled", "settle_steps", "time",
             "phi", "z", "z_support", "z_support_eq1", "n_arches", "arches_per_disk", "mean_arch_size", "ke"],
    "arches": ["run", "bed", "tap", "gamma", "criterion", "arch", "size", "span", "x_left", "x_right", "members"],
    "particles": ["run", "bed", "tap", "particle", "x", "y", "n_left", "n_right", "arch", "contacts"],
    "static_quality": ["run", "bed", "tap", "gamma", "criterion", "support_precision", "support_recall",
                       "mutual_precision", "mutual_recall"],
}


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    import shutil

    folder = tmp_path_factory.mktemp("rec") / "small-64"
    shutil.copytree(DATA, folder)
    paths = T.write_tables(folder, T.recording_tables(folder))
    return folder, paths


def test_schemas_are_pinned(written):
    folder, paths = written
    assert set(paths) == set(PINNED)
    for name, columns in PINNED.items():
        table = pa.parquet.read_table(paths[name])
        assert table.schema.names == columns
        assert table.schema == T.SCHEMAS[name]
    assert pa.parquet.read_table(paths["arches"]).schema.field("members").type == pa.list_(pa.int32())


def test_readable_by_pandas_and_datasets_and_rerun_replaces(written):
    folder, paths = written
    taps = pd.read_parquet(paths["taps"])
    assert len(taps) == 4 and list(taps["tap"]) == [0, 1, 2, 3]
    assert ds.dataset(folder / "tables" / "particles.parquet").count_rows() == 4 * 64
    T.write_tables(folder, T.recording_tables(folder))
    assert len(pd.read_parquet(paths["taps"])) == 4  # replaced, not appended


def test_a_write_that_fails_keeps_the_old_set_whole(tmp_path, monkeypatch):
    # Once, a full disk met by the third table left two new tables beside three old ones.
    tables = T.recording_tables(DATA)
    old = T.write_tables(tmp_path / "rec", tables)
    before = {name: path.read_bytes() for name, path in old.items()}
    real, calls = T.pq.write_table, []

    def full_on_the_third(table, where, **kwargs):
        calls.append(where)
        if len(calls) == 3:
            raise OSError(28, "No space left on device")
        return real(table, where, **kwargs)

    monkeypatch.setattr(T.pq, "write_table", full_on_the_third)
    renamed = {name: pa.table({"other": [1]}) for name in tables}
    with pytest.raises(OSError, match="No space"):
        T.write_tables(tmp_path / "rec", renamed)
    assert {name: path.read_bytes() for name, path in old.items()} == before
    assert sorted(p.name for p in (tmp_path / "rec" / "tables").iterdir()) == sorted(p.name for p in old.values())
    calls.clear()
    with pytest.raises(OSError, match="No space"):  # a first write: no tables/ folder is left either
        T.write_tables(tmp_path / "new", renamed)
    assert not (tmp_path / "new").exists()


def test_duckdb_reads_the_tables(written):
    duckdb = pytest.importorskip("duckdb")
    folder, _ = written
    glob = str(folder / "tables" / "arches.parquet")
    rows = duckdb.sql(f"SELECT criterion, count(*) AS n FROM read_parquet('{glob}') GROUP BY ALL ORDER BY criterion").fetchall()
    assert [r[0] for r in rows] == ["dynamic", "lowest", "random"] and all(r[1] > 0 for r in rows)


def test_arches_table_matches_particles_and_spans(written):
    _, paths = written
    arches = pd.read_parquet(paths["arches"])
    particles = pd.read_parquet(paths["particles"])
    taps = pd.read_parquet(paths["taps"])
    dynamic = arches[arches["criterion"] == "dynamic"]
    for tap, group in particles.groupby("tap"):
        recomputed = A.arches(group["n_left"].to_numpy(), group["n_right"].to_numpy())
        rows = dynamic[dynamic["tap"] == tap].sort_values("arch")
        assert [list(m) for m in rows["members"]] == [a.tolist() for a in recomputed]
        labels = group["arch"].to_numpy()
        for k, members in enumerate(recomputed):
            assert np.all(labels[members] == k)
        x = group["x"].to_numpy()  # rows are in particle order
        for members, span in zip(rows["members"], rows["span"]):
            assert span == abs(x[members[-1]] - x[members[0]])
        row = taps[taps["tap"] == tap].iloc[0]
        assert row["n_arches"] == len(recomputed)
        assert row["z"] == pytest.approx(group["contacts"].mean())
        undefined = int((group["n_left"] == U).sum() + (group["n_right"] == U).sum())
        assert row["z_support_eq1"] - row["z_support"] == pytest.approx(2 * undefined / 64)
        assert row["arches_per_disk"] == len(recomputed) / 64
        assert row["mean_arch_size"] == pytest.approx(np.mean([len(a) for a in recomputed]))


def test_taps_columns_from_the_log_and_static_rows_from_static_supports(written):
    # ke, amplitude and the static criteria's arches recomputed from the replayed log itself.
    from pipeline.replay import replay_log
    from tracker.contacts import key_pairs

    folder, paths = written
    taps = pd.read_parquet(paths["taps"]).set_index("tap")
    arches = pd.read_parquet(paths["arches"])
    runs = pd.read_parquet(paths["runs"]).iloc[0]
    result = replay_log(folder / "bed-000.mcap", keep_frames=True)
    for t in result.taps:
        f, row = t.frame, taps.loc[t.tap]
        inertia = runs["mass"] * runs["diameter"] ** 2 / 8  # a uniform disk, written out
        ke = 0.5 * runs["mass"] * np.sum(f["vx"] ** 2 + f["vy"] ** 2) + 0.5 * inertia * np.sum(f["omega"] ** 2)
        assert row["ke"] == pytest.approx(ke / 64, rel=1e-12)
        assert row["amplitude"] == pytest.approx(row["gamma"] / runs["omega"] ** 2, rel=1e-12)  # Gamma = A w^2
        i, j = key_pairs(64, t.state.contacts)  # z counted from the contact list, not per disk
        assert row["z"] == pytest.approx((len(i) + np.count_nonzero(j >= 0)) / 64, rel=1e-12)
        positions = np.column_stack([f["x"], f["y"]])
        for criterion in ("random", "lowest"):
            left, right = static_supports(positions, t.state.contacts, runs["box_width"], criterion,
                                          seed=T.static_seed(int(runs["seed"]), 0, t.tap))
            rows = arches[(arches["tap"] == t.tap) & (arches["criterion"] == criterion)].sort_values("arch")
            assert [list(m) for m in rows["members"]] == [a.tolist() for a in A.arches(left, right)]


# Static criteria on hand-built configurations. Disk 0 at (5, 5); partners below-left and
# below-right at the heights given; contacts are exactly the touching pairs.
def _keys(positions):
    pos = np.asarray(positions)
    n = len(pos)
    i, j = [], []
    for a in range(n):
        for b in range(a + 1, n):
            if np.hypot(*(pos[a] - pos[b])) < 1.0:
                i.append(a)
                j.append(b)
        if pos[a][1] < 0.5:
            i.append(a)
            j.append(-1)
        if pos[a][0] < 0.5:
            i.append(a)
            j.append(LEFT_WALL)
    return contact_set(n, i, j)


def test_triangle_lattice_every_disk_has_its_two_lower_neighbours():
    # Rows offset by half a disk, 0.80 and 0.85 apart: diagonal neighbours touch, side
    # neighbours (1.0 apart) do not. Each disk above the first row has exactly one pair, its
    # two neighbours below; a row end with one neighbour below has none. (With equal spacing
    # a disk, its lower-left and its upper-right neighbour are collinear: a chord through the
    # centre, which rounding may put on either side.)
    heights = (0.49, 1.29, 2.14)
    rows = [[(0.5 + k + 0.5 * (r % 2), heights[r]) for k in range(5)] for r in range(3)]
    pos = np.array([p for row in rows for p in row])
    keys = _keys(pos)
    expected = [(W, W)] * 5 + [(0, 1), (1, 2), (2, 3), (3, 4), (U, U)] + [(U, U), (5, 6), (6, 7), (7, 8), (8, 9)]
    for criterion in ("random", "lowest"):
        left, right = static_supports(pos, keys, 7.0, criterion, seed=1)
        assert list(zip(left.tolist(), right.tolist())) == expected


def test_single_arch_found_by_both_criteria():
    # Disks 1 and 2 lean on each other over a gap: 1 rests on 0 (left) and 2 (right); 2 on 1
    # (left) and 3 (right): a two-disk arch over disks 0 and 3 on the base.
    pos = np.array([(2.0, 0.49), (2.7, 1.1), (3.55, 1.25), (4.15, 0.49)])
    keys = _keys(pos)
    for criterion in ("random", "lowest"):
        left, right = static_supports(pos, keys, 10.0, criterion)
        assert (left[1], right[1]) == (0, 2) and (left[2], right[2]) == (1, 3)
        assert [a.tolist() for a in A.arches(left, right)] == [[1, 2]]


def test_three_candidate_pairs_lowest_is_deterministic_random_is_seeded():
    i = (5.0, 5.0)
    partners = [(4.2, 4.5), (4.1, 5.0), (5.8, 4.5), (5.9, 4.9)]  # two left, two right candidates
    pos = np.array([i] + partners)
    keys = _keys(pos)
    pairs = stabilizing_pairs(pos, 0, [1, 2, 3, 4], 10.0)
    assert len(pairs) >= 3
    left, right = static_supports(pos, keys, 10.0, "lowest")
    assert (left[0], right[0]) == (1, 3)  # the two lowest supports
    picks = {tuple(static_supports(pos, keys, 10.0, "random", seed=s)[k][0] for k in (0, 1)) for s in range(40)}
    assert len(picks) >= 2 and all(p in pairs for p in picks)
    a = static_supports(pos, keys, 10.0, "random", seed=7)
    b = static_supports(pos, keys, 10.0, "random", seed=7)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_agreement_scores():
    truth = (np.array([W, 0, U]), np.array([1, W, U]))
    assert agreement(*truth, *truth) == {"support_precision": 1.0, "support_recall": 1.0,
                                          "mutual_precision": 1.0, "mutual_recall": 1.0}
    half = (np.array([W, U, U]), np.array([1, W, U]))
    scores = agreement(*half, *truth)
    assert scores["support_precision"] == 1.0 and scores["support_recall"] == pytest.approx(3 / 4)
    assert np.isnan(scores["mutual_precision"]) and scores["mutual_recall"] == 0.0
