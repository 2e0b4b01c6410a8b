"""Run time against error (`arches bench --only accuracy`): what a larger step costs in accuracy.

Two kinds of error, for dt from 2e-5 up to the stability limit and both dashpot velocities
(sim/step.py: "predicted", the default, and "half_step", LAMMPS's):
- against analytic values: restitution and duration of head-on collisions, and the energy
  error of a bouncing bed without damping or friction (pipeline/accuracy.py);
- against a small-dt reference: ensemble statistics of settled beds (phi, z, z_support,
  arches per disk, mean arch size, share of two-disk arches) over SEEDS beds, each deposited
  and tapped TAPS times at GAMMA, with 95% confidence intervals over the beds.
The settle criterion is kept in time, not in steps: 10^4 steps of the paper's dt (1 sqrt(d/g)).
The figure docs/accuracy.png plots seconds per tap against the error of each statistic.
"""
from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np

from pipeline.accuracy import energy_error, restitution_error
from sim import Scene, max_stable_dt
from sim.simulation import SETTLE_STEPS

# 24, not 8: with 8 beds the paired test could not tell dt = 3e-4 from the reference (z: 3.389 +-
# 0.097 against 3.327 +- 0.050); with 24 it finds phi, z and z_support of 3e-4 shifted (2026-12-18).
SEEDS = 24
TAPS = 3
GAMMA = 2.0
REFERENCE_DT = 5e-5
ENSEMBLE_DTS = (1e-4, 2e-4, 3e-4)
COLLISION_DTS = (2e-5, 5e-5, 1e-4, 2e-4, 3e-4)
STATISTICS = ("phi", "z", "z_support", "arches_per_disk", "mean_arch_size", "share_size_2")
PAPER_DT = 1e-4
# Student's t, two-sided 95%, by degrees of freedom (scipy is not a dependency for one table).
T_95 = {1: 12.71, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306, 9: 2.262,
        10: 2.228, 11: 2.201, 15: 2.131, 20: 2.086, 30: 2.042}


def t_95(dof: int) -> float:
    return T_95[max(k for k in T_95 if k <= dof)] if dof < 30 else 1.96


def settle_steps(dt: float) -> int:
    """The paper's 10^4 steps at dt = 1e-4, as the same time at another dt."""
    return int(round(SETTLE_STEPS * PAPER_DT / dt))


def bench_accuracy(quick: bool = False, figure: Path | None = None) -> dict:
    """Print the tables; returns the ensemble rows (used to pick the `fast` preset)."""
    scene = Scene()
    print("### Run time against error")
    print()
    print(f"Machine load matters here only for the seconds; every error is deterministic. Stability "
          f"limit of the reference scene: dt <= {max_stable_dt(scene):.3g} (sim.max_stable_dt).")
    print()
    _collision_table(scene, quick)
    print()
    rows = _ensemble_table(scene, quick)
    if figure is not None:
        _plot(rows, figure)
        print()
        print(f"![run time against error]({figure.name})")
    return rows


def _collision_table(scene: Scene, quick: bool) -> None:
    dts = (5e-5, 1e-4, 3e-4) if quick else COLLISION_DTS
    pair = scene.replace(n_particles=2, gravity=0.0, velocity_std=0.0, box_width=20.0, fill_height=10.0)
    print("Head-on collisions against the analytic spring-dashpot (mean of 8 starts spread over a step) "
          "and the energy error without damping or friction (40 disks, 2 sqrt(d/g), mean of 3 beds):")
    print()
    print("| dt | dashpot velocity | e_n error disk-disk | e_n error disk-wall | t_c error disk-disk | energy error |")
    print("|---|---|---|---|---|---|")
    for dt in dts:
        energy = np.mean([energy_error(dt, seed) for seed in range(3)])
        for dashpot in ("predicted", "half_step"):
            s = pair.replace(dt=dt, dashpot_velocity=dashpot)
            (e_dd, tc_dd), (e_dw, _) = restitution_error(s, False), restitution_error(s, True)
            shown = f"{energy:.2e}" if dashpot == "predicted" else "(same: no dashpot)"
            print(f"| {dt:g} | {dashpot} | {100 * e_dd:.2f}% | {100 * e_dw:.2f}% | {100 * tc_dd:.2f}% | {shown} |",
                  flush=True)


def _ensemble(scene: Scene, seeds: int, taps: int, workers: int) -> dict:
    """Per-bed means of the statistics over its taps, and seconds per tap (one worker's)."""
    from pipeline.experiment import run_experiment
    from pipeline.protocols import Experiment, Protocol
    from pipeline.tables import recording_tables

    protocol = Protocol(kind="taps", beds=seeds, constant_gammas=(GAMMA,), constant_taps=taps,
                        settle_steps=settle_steps(scene.dt))
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        outcomes = run_experiment(Experiment(scene, protocol, "accuracy"), Path(tmp), workers=workers,
                                  report=lambda line: None)
        wall = time.perf_counter() - t0
        tables = recording_tables(Path(tmp), static=False)
    taps_table = tables["taps"].to_pandas()
    taps_table = taps_table[taps_table["phase"] != "deposit"]
    arches = tables["arches"].to_pandas()
    arches = arches[(arches["criterion"] == "dynamic") & (arches["tap"] > 0)]  # tap 0: the deposit
    per_bed = {name: [] for name in STATISTICS}
    for bed, rows in taps_table.groupby("bed"):
        for name in STATISTICS[:-1]:
            per_bed[name].append(float(rows[name].mean()))
        sizes = arches[arches["bed"] == bed]["size"]
        per_bed["share_size_2"].append(float((sizes == 2).mean()) if len(sizes) else math.nan)
    saved = [e for o in outcomes for e in o.saved if e.phase != "deposit"]
    return {"dt": scene.dt, "dashpot": scene.dashpot_velocity, "per_bed": per_bed, "wall": wall,
            "seconds_per_tap": float(np.mean([e.wall_seconds for e in saved])),
            "steps_per_tap": float(np.mean([e.settle_steps for e in saved])),
            "unsettled": sum(not e.settled for e in saved)}


def _interval(values) -> tuple[float, float]:
    v = np.asarray(values, dtype=float)
    return float(v.mean()), t_95(len(v) - 1) * float(v.std(ddof=1)) / math.sqrt(len(v))


def _differs(values, reference) -> bool:
    """Whether the mean of values differs from that of reference (the same beds, in order) at the
    5% level: a paired t-test."""
    d = np.asarray(values, dtype=float) - np.asarray(reference, dtype=float)
    if len(d) < 2:
        return False
    spread = float(d.std(ddof=1))
    if spread == 0.0:  # the same shift on every bed (none, for the reference itself)
        return float(d.mean()) != 0.0
    return abs(float(d.mean())) > t_95(len(d) - 1) * spread / math.sqrt(len(d))


def _ensemble_table(scene: Scene, quick: bool) -> list[dict]:
    seeds, taps = (3, 1) if quick else (SEEDS, TAPS)
    variants = [(REFERENCE_DT, "predicted")] + [(dt, "predicted") for dt in (ENSEMBLE_DTS[:2] if quick else ENSEMBLE_DTS)]
    variants.append((PAPER_DT, "half_step"))
    print(f"Settled beds: {seeds} beds (seeds 1..{seeds}) per row, each deposited and tapped {taps} times at "
          f"Gamma = {GAMMA}; a bed's statistics are the means over its taps, the row gives the mean over beds "
          f"and the 95% confidence half-width (Student's t). The reference is dt = {REFERENCE_DT:g}; a "
          f"statistic marked * lies outside the reference's confidence interval; one marked ! differs from "
          f"the reference at the 5% level by a paired t-test over the beds (bed k of every row starts from "
          f"seed k), which, unlike the first mark, allows for the reference's own noise: two rows of the "
          f"same dt from other seeds would fall outside each other's interval about one time in seven. "
          f"Seconds per tap are those of one of two workers running side by side.")
    print()
    print("| dt | dashpot | steps per tap | s per tap | " + " | ".join(STATISTICS) + " |")
    print("|---|---|---|---|" + "---|" * len(STATISTICS))
    rows = []
    reference = None
    for dt, dashpot in variants:
        row = _ensemble(scene.replace(dt=dt, dashpot_velocity=dashpot), seeds, taps, workers=2)
        row["stats"] = {name: _interval(row["per_bed"][name]) for name in STATISTICS}
        if reference is None:
            reference = row
        row["inside"] = {name: abs(row["stats"][name][0] - reference["stats"][name][0]) <= reference["stats"][name][1]
                         for name in STATISTICS}
        row["differs"] = {name: _differs(row["per_bed"][name], reference["per_bed"][name]) for name in STATISTICS}
        row["error"] = {name: abs(row["stats"][name][0] / reference["stats"][name][0] - 1) for name in STATISTICS}
        cells = " | ".join(f"{m:.4f} ± {h:.4f}{'' if row['inside'][name] else ' *'}{' !' if row['differs'][name] else ''}"
                           for name, (m, h) in row["stats"].items())
        flag = f" ({row['unsettled']} taps unsettled)" if row["unsettled"] else ""
        print(f"| {dt:g} | {dashpot} | {row['steps_per_tap']:,.0f}{flag} | {row['seconds_per_tap']:.2f} | {cells} |",
              flush=True)
        rows.append(row)
    return rows


def _plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    # A line joins the rows of one dashpot velocity in order of dt; the half-step row, of another
    # scheme, is drawn as its own marks (joined in table order, it zigzagged through the others).
    predicted = sorted((r for r in rows[1:] if r["dashpot"] == "predicted"), key=lambda r: r["dt"])
    others = [r for r in rows[1:] if r["dashpot"] != "predicted"]
    for name in ("phi", "z", "z_support", "arches_per_disk"):
        line, = ax.plot([r["seconds_per_tap"] for r in predicted],
                        [max(r["error"][name], 1e-6) for r in predicted], "o-", label=name)
        if others:
            ax.plot([r["seconds_per_tap"] for r in others], [max(r["error"][name], 1e-6) for r in others],
                    "s", color=line.get_color(), fillstyle="none")
        # What the reference itself cannot resolve: its 95% half-width, relative to its mean.
        mean, half = rows[0]["stats"][name]
        ax.axhline(half / abs(mean), color=line.get_color(), linestyle=":", linewidth=1)
    for r in rows[1:]:
        ax.annotate(f"{r['dt']:g}{' half' if r['dashpot'] == 'half_step' else ''}",
                    (r["seconds_per_tap"], max(r["error"]["phi"], 1e-6)), fontsize=7)
    ax.set_xlabel("seconds per tap (one of two workers)")
    ax.set_ylabel(f"relative difference from dt = {rows[0]['dt']:g}\n(dotted: its 95% half-width)")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
