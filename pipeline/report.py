"""`arches report RECORDING`: the paper's figures and key numbers, from the tables alone.

Error bars are standard errors over the saved configurations that share a Gamma (every bed
and every tap at that Gamma). Fig. 3 and 4 use the reversible branch (all taps when a
recording has none); Figs. 5-7 use two Gammas: those of the constant-Gamma runs if there are
any, else the lowest and the highest Gamma of the reversible branch.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline import recording
from pipeline.tables import SCHEMAS
from tracker.span_model import span_density

FIGURES = ("fig2_snapshots.png", "fig3_z_phi.png", "fig4_arches_per_disk.png", "fig5_arch_sizes.png",
           "fig6_spans.png", "fig7_static_criteria.png")


class ReportError(ValueError):
    """Tables that are missing or cannot make a report (one line)."""


# The columns the figures read, per table (pipeline/tables.py defines them all).
COLUMNS = {"taps": ("run", "bed", "tap", "phase", "branch", "gamma", "phi", "z", "z_support", "arches_per_disk"),
           "arches": ("run", "bed", "tap", "criterion", "size", "span", "members"),
           "particles": ("run", "bed", "tap", "x", "y", "arch"),
           "runs": ("n_particles", "box_width")}


def _kind(t: pa.DataType) -> str:
    """What the figures need of a column: tables edited with pandas come back with other widths
    (int64 for int32, large_string for string), which are as good."""
    if pa.types.is_dictionary(t):  # pandas' category columns
        t = t.value_type
    if pa.types.is_integer(t) or pa.types.is_floating(t):
        return "number"
    if pa.types.is_string(t) or pa.types.is_large_string(t):
        return "string"
    if pa.types.is_list(t) or pa.types.is_large_list(t):
        return "list"
    return str(t)


def _load(folder: Path) -> dict[str, pd.DataFrame]:
    tables = {}
    for name, columns in COLUMNS.items():
        path = folder / "tables" / f"{name}.parquet"
        if not path.exists():
            raise ReportError(f"{path} is missing: run `arches replay {folder}` first")
        try:
            with open(path, "rb") as f:  # a file, not a path: pyarrow takes UTF-8 paths only
                table = pq.read_table(f)
        except (OSError, ValueError) as exc:  # pyarrow's ArrowInvalid is a ValueError
            raise ReportError(f"{path} cannot be read ({exc}): run `arches replay {folder}` again") from None
        missing = [c for c in columns if c not in table.schema.names]
        if missing:
            raise ReportError(f"{path} is not an arches {name} table (no column {missing[0]!r})")
        wrong = [c for c in columns if _kind(table.schema.field(c).type) != _kind(SCHEMAS[name].field(c).type)]
        if wrong:  # a gamma of strings was a traceback deep in a figure
            raise ReportError(f"{path} is not an arches {name} table (column {wrong[0]!r} holds "
                              f"{table.schema.field(wrong[0]).type}, not {_kind(SCHEMAS[name].field(wrong[0]).type)}s)")
        tables[name] = table.to_pandas()
    for name in ("taps", "runs"):
        if tables[name].empty:
            raise ReportError(f"{folder}: the {name} table is empty")
    if (tables["taps"]["branch"] == "deposit").all():
        raise ReportError(f"{folder} holds deposits only: the figures need taps (record a protocol with taps)")
    return tables


def _keys(configs: pd.DataFrame) -> set:
    """The saved configurations of a taps selection, as (run, bed, tap)."""
    return set(zip(configs["run"], configs["bed"], configs["tap"]))


def _of_configs(df: pd.DataFrame, keys: set) -> pd.DataFrame:
    """The rows of df that belong to one of the saved configurations `keys`."""
    return df[np.array([k in keys for k in zip(df["run"], df["bed"], df["tap"])], dtype=bool)]


def _by_gamma(df: pd.DataFrame, column: str) -> pd.DataFrame:
    g = df.groupby(df["gamma"].round(6))[column]
    out = pd.DataFrame({"mean": g.mean(), "count": g.count(), "std": g.std(ddof=1)})
    out["err"] = (out["std"] / np.sqrt(out["count"])).fillna(0.0)
    return out


def _reversible(taps: pd.DataFrame) -> pd.DataFrame:
    """The reversible branch's configurations; without one (a recording of constant taps), every
    tap's, the constant runs' starting copies left out (they repeat a configuration)."""
    rev = taps[taps["branch"] == "reversible"]
    return rev if not rev.empty else taps[(taps["branch"] != "deposit") & (taps["phase"] != "start")]


def _reversible_label(taps: pd.DataFrame) -> str:
    """What _reversible(taps) holds, for the figures and the report's lines."""
    return "reversible branch" if (taps["branch"] == "reversible").any() else "all taps, there being no reversible branch"


def _two_gammas(taps: pd.DataFrame) -> list[float]:
    """The constant runs' lowest and highest Gamma, completed from the reversible branch."""
    constant = sorted(taps[taps["phase"] == "constant"]["gamma"].round(6).unique())
    rev = sorted(_reversible(taps)["gamma"].round(6).unique())
    if len(constant) >= 2:
        return [constant[0], constant[-1]]
    return sorted(set(constant) | ({rev[0], rev[-1]} if not constant else {rev[-1]} if rev else set()))[:2]


def _configs_at(taps: pd.DataFrame, gamma: float) -> pd.DataFrame:
    """Saved configurations at gamma: the constant runs' taps if any, else the reversible ones."""
    at = taps[(taps["gamma"].round(6) == gamma) & (taps["phase"] == "constant")]
    return at if not at.empty else _reversible(taps)[_reversible(taps)["gamma"].round(6) == gamma]


def _n_of_s(arches: pd.DataFrame, configs: pd.DataFrame, n: int, criterion: str) -> tuple[np.ndarray, np.ndarray]:
    """Mean n(s) per configuration (s = 1 counts disks in no arch) and its standard error."""
    keys = _keys(configs)
    sub = _of_configs(arches[arches["criterion"] == criterion], keys)
    counts = np.zeros((len(keys), n + 1))
    index = {k: i for i, k in enumerate(sorted(keys))}
    for (run, bed, tap), group in sub.groupby(["run", "bed", "tap"]):
        row = index[(run, bed, tap)]
        sizes = group["size"].to_numpy()
        np.add.at(counts[row], sizes, 1)
    counts[:, 1] = n - counts @ np.arange(n + 1)  # disks in no arch of two or more
    mean = counts.mean(axis=0)
    err = counts.std(axis=0, ddof=1) / np.sqrt(len(keys)) if len(keys) > 1 else np.zeros(n + 1)
    return mean, err


def _beds_text(runs: pd.DataFrame, n: int) -> str:
    """The recording's beds and the constant-Gamma runs started from them (each a log, numbered as
    a bed: the runs table has a row per log)."""
    constant = int((runs["start_log"] != "").sum()) if "start_log" in runs else 0
    beds = len(runs) - constant
    text = f"{beds} bed{'s' if beds != 1 else ''} of {n} disks"
    return text + (f" and {constant} constant-Gamma run{'s' if constant != 1 else ''} started from them "
                   f"({len(runs)} logs)" if constant else "")


def make_report(folder: Path, force: bool = False) -> list[Path]:
    """Write folder/figures/ and folder/report.md; existing ones are replaced only with force.
    Drawn into figures.tmp first: a failure (a full disk, Ctrl-C) leaves the old ones or none,
    never half a set that a second report would refuse to replace without --force."""
    folder = Path(folder)
    for made in (folder / "report.md", folder / "figures"):
        if made.exists() and not force:
            raise ReportError(f"{made} exists; use --force to replace report.md and figures/")
    stage, text = folder / "figures.tmp", folder / "report.md.tmp"
    shutil.rmtree(stage, ignore_errors=True)  # left by a report that was killed
    stage.mkdir()
    try:
        names, lines = _draw(folder, stage)
        text.write_text("\n".join(lines) + "\n", errors="replace")  # a path's bytes that are not UTF-8
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        text.unlink(missing_ok=True)
        raise
    (folder / "figures").mkdir(exist_ok=True)
    for name in names:  # one by one: anything else of the user's in figures/ stays
        os.replace(stage / name, folder / "figures" / name)
    stage.rmdir()
    os.replace(text, folder / "report.md")
    return [folder / "figures" / name for name in names] + [folder / "report.md"]


def _draw(folder: Path, out: Path) -> tuple[list[str], list[str]]:
    """The figures, drawn into out, and the lines of report.md."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = _load(folder)
    taps, arches, particles, runs = t["taps"], t["arches"], t["particles"], t["runs"]
    n = int(runs["n_particles"].iloc[0])
    width = float(runs["box_width"].iloc[0])
    rev, rev_label = _reversible(taps), _reversible_label(taps)
    gammas = _two_gammas(taps)
    starts = int((taps["phase"] == "start").sum())
    left = recording.unfinished(folder)
    lines = [f"# arches report: {recording.run_name(folder)}", ""] + ([f"**Not finished**: {left}. The figures use the "
                                                          "configurations recorded so far.", ""] if left else []) + [
             f"{_beds_text(runs, n)}, {len(taps)} saved configurations "
             f"({int((taps['branch'] == 'reversible').sum())} on the reversible branch"
             + (f"; {starts} of them the constant runs' starting configurations, copies of their parents' taps"
                if starts else "") + "). "
             f"Figs. 3 and 4 and the peak below: {rev_label}. Figs. 2, 5, 6, 7 and the lines per Gamma: "
             "the constant runs' taps at that Gamma (their starting copies left out), else the reversible "
             "branch's. Error bars: standard errors over the configurations at each Gamma. Fits: a second-"
             "order polynomial in s of the natural log of the mean n(s) per configuration, s = 1 counting "
             "the disks in no arch.", ""]
    static = [c for c in ("random", "lowest") if (arches["criterion"] == c).any()]
    if not static:
        lines += ["Fig. 7 shows the dynamic supports only: the tables hold no static criteria (replayed with "
                  "--no-static; `arches replay --force` without it adds them).", ""]

    # Fig. 3: z, z_support (reversible) and phi; both branches' phi in a panel of their own (the
    # paper's inset), which an inset drawn over (b) hid part of the data behind.
    branches = {branch: _by_gamma(taps[taps["branch"] == branch], "phi") for branch in ("irreversible", "reversible")}
    branches = {branch: g for branch, g in branches.items() if not g.empty}  # none in a recording of constant taps
    fig, axes = plt.subplots(1, 3 if branches else 2, figsize=(14 if branches else 10, 4))
    a, b = axes[0], axes[1]
    for column, label, style in (("z", "<z>", "--o"), ("z_support", "<z>_support", "-s")):
        g = _by_gamma(rev, column)
        a.errorbar(g.index, g["mean"], yerr=g["err"], fmt=style, ms=3, label=label)
    a.set_xlabel("Gamma"), a.set_ylabel("contacts per disk"), a.legend(), a.set_title(f"(a) {rev_label}")
    g = _by_gamma(rev, "phi")
    b.errorbar(g.index, g["mean"], yerr=g["err"], fmt="-o", ms=3)
    b.set_xlabel("Gamma"), b.set_ylabel("phi"), b.set_title("(b) packing fraction")
    if branches:
        c = axes[2]
        for branch, g in branches.items():
            c.plot(g.index, g["mean"], "-", lw=1, label=branch)
        c.set_xlabel("Gamma"), c.set_ylabel("phi"), c.legend(fontsize=7), c.set_title("(c) both branches")
    fig.tight_layout()
    paths = [out / "fig3_z_phi.png"]
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    # Fig. 4: arches per disk.
    fig, ax = plt.subplots(figsize=(5, 4))
    g = _by_gamma(rev, "arches_per_disk")
    ax.errorbar(g.index, g["mean"], yerr=g["err"], fmt="-o", ms=3)
    ax.set_xlabel("Gamma"), ax.set_ylabel("arches per disk")
    fig.tight_layout()
    paths.append(out / "fig4_arches_per_disk.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    if not g.empty:
        peak = g["mean"].idxmax()
        lines.append(f"- arches per disk, {rev_label}: peak at Gamma {peak:.3g}, {g['mean'].max():.4f}")

    # Fig. 5: n(s) at two Gammas with second-order polynomial fits of log n(s).
    fig, ax = plt.subplots(figsize=(5, 4))
    lowest = np.inf
    for gamma, marker in zip(gammas, ("^", "v")):
        mean, err = _n_of_s(arches, _configs_at(taps, gamma), n, "dynamic")
        s = np.nonzero(mean > 0)[0]
        s = s[s >= 1]
        bars = ax.errorbar(s, mean[s], yerr=err[s], fmt=marker, label=f"Gamma = {gamma:g}")
        lowest = min(lowest, mean[s].min(initial=np.inf))
        if len(s) >= 3:
            coef = np.polyfit(s, np.log(mean[s]), 2)
            fine = np.linspace(s.min(), s.max(), 50)
            ax.plot(fine, np.exp(np.polyval(coef, fine)), "-", lw=1, color=bars[0].get_color())
            lines.append(f"- Gamma {gamma:g}: ln n(s) = {coef[0]:.3f} s^2 {'-' if coef[1] < 0 else '+'} "
                         f"{abs(coef[1]):.3f} s {'-' if coef[2] < 0 else '+'} {abs(coef[2]):.3f}")
    ax.set_yscale("log"), ax.set_xlabel("s"), ax.set_ylabel("n(s)"), ax.legend()
    if np.isfinite(lowest):  # an error bar down to 0 (one arch of a size) would stretch the axis to 1e-17
        ax.set_ylim(bottom=lowest / 3)
    fig.tight_layout()
    paths.append(out / "fig5_arch_sizes.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    # Fig. 6: span distributions for s = 2, 3, 4 with the restricted random walk model.
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.5))
    for s_size, ax in zip((2, 3, 4), axes):
        bins = np.linspace(0, s_size - 1, 4 * (s_size - 1) * 5 + 1)
        centres = 0.5 * (bins[1:] + bins[:-1])
        for gamma, style in zip(gammas, (":", "--")):
            sub = arches[(arches["criterion"] == "dynamic") & (arches["size"] == s_size)]
            spans = _of_configs(sub, _keys(_configs_at(taps, gamma)))["span"]
            if len(spans):
                density, _ = np.histogram(spans, bins=bins, density=True)
                ax.plot(centres, density, style, label=f"Gamma = {gamma:g}")
        ax.plot(centres, span_density(s_size, bins, samples=100_000), "-", color="k", lw=1, label="model")
        ax.set_title(f"s = {s_size}"), ax.set_xlabel("span (d)")
    axes[0].set_ylabel("density"), axes[0].legend(fontsize=7)
    fig.tight_layout()
    paths.append(out / "fig6_spans.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    # Fig. 7: n(s) from the dynamic supports and both static criteria, high Gamma (low in an inset).
    fig, ax = plt.subplots(figsize=(5, 4))
    for gamma, target in zip(gammas[::-1], (ax, ax.inset_axes([0.55, 0.55, 0.4, 0.38]))):
        for criterion, marker in [("dynamic", "o")] + [(c, m) for c, m in (("random", "^"), ("lowest", "v")) if c in static]:
            mean, _ = _n_of_s(arches, _configs_at(taps, gamma), n, criterion)
            s = np.nonzero(mean > 0)[0]
            s = s[s >= 2]
            target.plot(s, mean[s], marker, ms=4 if target is ax else 2, label=criterion)
        target.set_yscale("log")
        target.set_title(f"Gamma = {gamma:g}", fontsize=8 if target is not ax else 10)
    ax.set_xlabel("s"), ax.set_ylabel("n(s)"), ax.legend(loc="lower left", fontsize=7)
    fig.tight_layout()
    paths.append(out / "fig7_static_criteria.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    # Fig. 2: a low- and a high-Gamma configuration with the arch links drawn.
    fig, axes = plt.subplots(1, max(1, len(gammas)), figsize=(5 * max(1, len(gammas)), 8), squeeze=False)
    for gamma, ax in zip(gammas, axes[0]):
        config = _configs_at(taps, gamma).iloc[-1]
        disks = particles[(particles["run"] == config["run"]) & (particles["bed"] == config["bed"])
                          & (particles["tap"] == config["tap"])]
        x, y = disks["x"].to_numpy(), disks["y"].to_numpy()
        for xi, yi, in_arch in zip(x, y, disks["arch"].to_numpy() >= 0):
            ax.add_patch(plt.Circle((xi, yi), 0.5, fill=False, lw=0.4, color="0.3" if not in_arch else "tab:red"))
        for members in arches[(arches["criterion"] == "dynamic") & (arches["run"] == config["run"])
                              & (arches["bed"] == config["bed"]) & (arches["tap"] == config["tap"])]["members"]:
            ax.plot(x[list(members)], y[list(members)], "-", color="tab:blue", lw=1.5)
        ax.set_xlim(0, width), ax.set_ylim(0, y.max() + 1), ax.set_aspect("equal")
        ax.set_title(f"Gamma = {gamma:g} (bed {config['bed']}, tap {config['tap']})")
    fig.tight_layout()
    paths.insert(0, out / "fig2_snapshots.png")
    fig.savefig(paths[0], dpi=120)
    plt.close(fig)

    for gamma in gammas:
        at = _configs_at(taps, gamma)
        lines.append(f"- Gamma {gamma:g} ({len(at)} configurations): phi {at['phi'].mean():.4f}, z {at['z'].mean():.3f}, "
                     f"z_support {at['z_support'].mean():.3f}, arches per disk {at['arches_per_disk'].mean():.4f}")
    lines.append("")
    lines += [f"![{p.stem}](figures/{p.name})" for p in paths]
    return [path.name for path in paths], lines
