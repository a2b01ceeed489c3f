#!/usr/bin/python3
"""Plots a study of `cardiobo experiment STUDY.yaml -o DIR` (docs/study.md): the comparison of the
estimation methods over the cases (Fig. 2 of Dhamala et al., MICCAI 2018) and, per case, the truth
and every method's estimate of theta on the heart (Fig. 3).

DIR/results.csv (one row per case x method) gives the bars of OUT/study_metrics.png: one bar per
method, in the order the methods first appear in the file, for Dice, RMSE and model evaluations
(log scale); the height is the mean over the cases that method finished (finite Dice and RMSE, and
in DIR/results.h5 a method group with metrics and finished != 0 where that group exists), the error
bar the sample standard deviation (none for one case); n under each bar.

DIR/results.h5 (schema cardiobo.experiment) gives OUT/study_theta_CASE.png for each chosen case
(--cases; default the first two cases of results.csv): one panel for the truth and one per method,
the heart's nodes projected on the two principal axes of their coordinates (SVD of the centred
node cloud; drawn far-to-near along the third axis, so a panel shows the side facing +axis 3), the
colour theta on the fixed scale [0.15, 0.5] shared by every panel; nodes without an estimate grey.
A case with an FH method whose group has hierarchy/ gets one more panel per such method: the tree's
progress, one marker per (level, partition) at its size in nodes (log scale), coloured by its theta
at that level, filled when it split into its children, hollow when it stopped (homogeneous, a leaf,
or too small); the partitions of one level spread a little sideways, smallest left.

Usage:
  /usr/bin/python3 tools/plot_study.py study/
  /usr/bin/python3 tools/plot_study.py study/ --cases small-lateral gen-0 --output-dir figures/

Prints the path of every PNG it writes, one a line. Errors are one line
"plot_study.py: error: FILE: problem" on stderr and exit code 1; every input is read and checked
before the first figure is written. Each PNG is written to NAME.tmp.png first and renamed onto
NAME.png, so a failed run leaves no partial figure.
(/usr/bin/python3 because it is the interpreter with Debian's python3-h5py and matplotlib.)
"""

import argparse
import csv
import math
import os
import sys

try:
    import h5py  # noqa: F401  (read by cardiobo_files; checked here for the one-line message)
    import numpy as np
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import cm, colors, ticker
    from matplotlib.lines import Line2D
except ImportError as error:
    print(f"plot_study.py: {error} (run with /usr/bin/python3, which has h5py and matplotlib)",
          file=sys.stderr)
    sys.exit(1)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cardiobo_files import (EXPERIMENT_SCHEMA, PlotError, dataset, number_attribute,  # noqa: E402
                           open_cardiobo, read_heart_nodes, read_run, save_png, text)

PROG = "plot_study.py"
CSV_NAME, H5_NAME = "results.csv", "results.h5"
CSV_COLUMNS = ("case", "heart", "segments", "method", "kind", "evaluations", "budget", "dice",
               "rmse", "truth_infarct_fraction", "estimate_infarct_fraction",
               "vae_reconstruction_dice", "best_value", "seconds", "stop_reason")
CSV_NUMBERS = ("evaluations", "budget", "dice", "rmse", "truth_infarct_fraction",
               "estimate_infarct_fraction", "vae_reconstruction_dice", "best_value", "seconds")
THETA_RANGE = (0.15, 0.5)  # the paper's healthy and infarct levels: every theta panel's colour scale
TRUTH_THRESHOLD = 0.18     # the truth's infarct (include/cardiobo/inference/metrics.hpp)
KIND_COLOURS = {"bo-vae": "C0", "fs": "C1", "fh": "C2"}
NAN_GREY = "0.75"
DEFAULT_CASES = 2


# ---- reading ------------------------------------------------------------------------------------

def read_csv(path):
    """The rows of results.csv as dicts, the numeric columns as float (nan allowed)."""
    if not os.path.exists(path):
        raise PlotError(path, "no such file")
    if os.path.isdir(path):
        raise PlotError(path, "is a folder, not a CSV file")
    try:
        with open(path, newline="", encoding="utf-8") as f:
            lines = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise PlotError(path, f"cannot read: {error}")
    if not lines:
        raise PlotError(path, "empty (expected the header " + ",".join(CSV_COLUMNS) + ")")
    header = [name.strip() for name in lines[0]]
    missing = [name for name in CSV_COLUMNS if name not in header]
    if missing:
        raise PlotError(path, "header lacks column(s) " + ", ".join(missing) +
                        " (not the results.csv of cardiobo experiment)")
    rows = []
    for number, fields in enumerate(lines[1:], start=2):
        if not fields or all(not field.strip() for field in fields):
            continue
        if len(fields) > len(header) and header[-1] == "stop_reason":
            fields = fields[:len(header) - 1] + [",".join(fields[len(header) - 1:])]
        if len(fields) != len(header):
            raise PlotError(path, f"line {number}: {len(fields)} fields, expected {len(header)}")
        row = dict(zip(header, (field.strip() for field in fields)))
        for name in CSV_NUMBERS:
            try:
                row[name] = float(row[name])
            except ValueError:
                raise PlotError(path, f"line {number}: {name} '{row[name]}' is not a number")
        if not row["case"] or not row["method"]:
            raise PlotError(path, f"line {number}: empty case or method")
        rows.append(row)
    if not rows:
        raise PlotError(path, "no rows (a study with no case x method)")
    return rows


def first_appearance(values):
    return list(dict.fromkeys(values))


def read_results(path, chosen_cases, method_order):
    """From results.h5: which runs finished, and for each chosen case what its figure needs."""
    f, _ = open_cardiobo(path, (EXPERIMENT_SCHEMA,))
    with f:
        study = text(f.attrs["study"]) if "study" in f.attrs else ""
        finished = {}  # (case, method) -> bool, for every method group in the file
        if "cases" in f:
            for case, group in f["cases"].items():
                if "methods" not in group:
                    continue
                for method, run in group["methods"].items():
                    done = number_attribute(run.attrs, "finished")
                    finished[(case, method)] = "dice" in run.attrs and done != 0.0
        cases = [read_case(f, path, case, method_order) for case in chosen_cases]
    return study, finished, cases


def read_case(f, path, case, method_order):
    group_name = f"/cases/{case}"
    if group_name.lstrip("/") not in f:
        raise PlotError(path, f"missing group {group_name} (the case is in {CSV_NAME})")
    group = f[group_name]
    if "heart" not in group.attrs:
        raise PlotError(path, f"{group_name}: missing attribute heart")
    heart = text(group.attrs["heart"])
    nodes, _ = read_heart_nodes(f, path, heart, min_nodes=3, with_segment=False)
    n = len(nodes)
    truth = dataset(f, path, f"{group_name}/truth_theta", (n,)).astype(float)
    methods_group = group.get("methods")
    names = list(methods_group) if methods_group is not None else []
    names = [m for m in method_order if m in names] + [m for m in names if m not in method_order]
    runs = [read_run(f, path, f"{group_name}/methods/{method}", method=method, nodes=n,
                     evaluations=False) for method in names]
    return {
        "case": case, "heart": heart, "nodes": nodes, "truth": truth, "runs": runs,
        "segments": text(group.attrs.get("segments", "")),
        "vae_dice": number_attribute(group.attrs, "vae_reconstruction_dice"),
    }


# ---- statistics and geometry --------------------------------------------------------------------

def method_summary(rows, finished=None):
    """Per method (order of first appearance): {metric: (mean, sample sd, n)} over the rows that
    finished: finite dice and rmse, and finished[(case, method)] true where finished has the key."""
    finished = finished or {}
    summary = {}
    for method in first_appearance(row["method"] for row in rows):
        kept = [row for row in rows if row["method"] == method
                and math.isfinite(row["dice"]) and math.isfinite(row["rmse"])
                and finished.get((row["case"], method), True)]
        stats = {}
        for metric in ("dice", "rmse", "evaluations"):
            values = np.array([row[metric] for row in kept], dtype=float)
            values = values[np.isfinite(values)]
            mean = float(values.mean()) if len(values) else math.nan
            sd = float(values.std(ddof=1)) if len(values) > 1 else math.nan
            stats[metric] = (mean, sd, len(values))
        kinds = first_appearance(row["kind"] for row in rows if row["method"] == method)
        summary[method] = {"kind": kinds[0], "stats": stats}
    return summary


def principal_projection(nodes):
    """(u, v, w): the centred nodes on their three principal axes (right singular vectors, largest
    spread first), each axis signed so that its largest component is positive (reproducible)."""
    centred = nodes - nodes.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    for k in range(len(vt)):
        if vt[k][np.argmax(np.abs(vt[k]))] < 0:
            vt[k] = -vt[k]
    coordinates = centred @ vt.T
    return coordinates[:, 0], coordinates[:, 1], coordinates[:, 2]


def theta_colours():
    """inferno without its pale-yellow top (invisible on white); (cmap, norm) for [0.15, 0.5]."""
    cmap = colors.ListedColormap(plt.get_cmap("inferno")(np.linspace(0.0, 0.85, 256)), name="theta")
    cmap.set_bad(NAN_GREY)
    return cmap, colors.Normalize(*THETA_RANGE)


def number(value, digits=2):
    return "–" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


# ---- figures ------------------------------------------------------------------------------------

def metrics_figure(summary, title):
    methods = list(summary)
    x = np.arange(len(methods))
    fig, axes = plt.subplots(1, 3, figsize=(max(9.0, 3 * (1.2 + 0.45 * len(methods))), 4.2),
                             constrained_layout=True)
    panels = (("dice", "Dice", False), ("rmse", "RMSE of θ", False), ("evaluations", "evaluations", True))
    bar_colours = [KIND_COLOURS.get(summary[m]["kind"], "C7") for m in methods]
    for ax, (metric, label, log) in zip(axes, panels):
        means = np.array([summary[m]["stats"][metric][0] for m in methods])
        sds = np.array([summary[m]["stats"][metric][1] for m in methods])
        counts = [summary[m]["stats"][metric][2] for m in methods]
        heights = np.where(np.isfinite(means), means, 0.0)
        if log:
            heights = np.maximum(heights, 1e-9)
        sd = np.where(np.isfinite(sds), sds, 0.0)
        lower = np.minimum(sd, heights * 0.95) if log else np.minimum(sd, heights)
        ax.bar(x, heights, color=bar_colours, edgecolor="k", linewidth=0.5, width=0.7)
        ax.errorbar(x, heights, yerr=[lower, sd], fmt="none", ecolor="k", capsize=3, lw=1)
        if log:
            ax.set_yscale("log")
            finite = means[np.isfinite(means) & (means > 0)]
            top = float(np.nanmax(np.where(np.isfinite(means), means + sd, np.nan))) if finite.size else 10.0
            ax.set_ylim(min(1.0, 0.5 * finite.min()) if finite.size else 1.0, top * 2.0)
        else:  # room above the highest error bar for its n
            top = float(np.max(heights + sd)) if len(methods) else 0.0
            ax.set_ylim(0.0, max(1.05 if metric == "dice" else 1e-6, 1.15 * top))
        for k, count in enumerate(counts):
            if count:
                ax.annotate(f"n={count}", (x[k], heights[k] + sd[k]), xytext=(0, 2),
                            textcoords="offset points", ha="center", va="bottom", fontsize=7)
            else:
                ax.annotate("none\nfinished", (x[k], 0), xycoords=("data", "axes fraction"),
                            xytext=(0, 3), textcoords="offset points", ha="center", va="bottom",
                            fontsize=7, color="0.3")
        ax.set_xticks(x)
        ax.set_xticklabels(methods, rotation=35, ha="right", fontsize=9)
        ax.set_title(label)
        ax.grid(axis="y", alpha=0.3)
        ax.set_axisbelow(True)
    fig.suptitle(title)
    return fig


def theta_panel(ax, projection, values, size, cmap, norm, title):
    u, v, w = projection
    order = np.argsort(w)  # far first: the side facing +axis 3 is drawn last
    shown = np.ma.masked_invalid(values[order])
    ax.scatter(u[order], v[order], c=shown, cmap=cmap, norm=norm, s=size, linewidths=0,
               plotnonfinite=True)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    for spine in ax.spines.values():
        spine.set_visible(False)
    ax.set_title(title, fontsize=10)


def hierarchy_panel(ax, hierarchy, cmap, norm, method):
    level, nodes = hierarchy["level"], hierarchy["nodes"]
    x = level.astype(float).copy()
    for lv in np.unique(level):  # spread one level's partitions sideways, smallest left
        at = np.flatnonzero(level == lv)
        at = at[np.argsort(nodes[at], kind="stable")]
        if len(at) > 1:
            x[at] = lv + np.linspace(-0.28, 0.28, len(at))
    rgba = cmap(norm(np.nan_to_num(hierarchy["theta"], nan=THETA_RANGE[0])))
    rgba[~np.isfinite(hierarchy["theta"])] = colors.to_rgba(NAN_GREY)
    split = hierarchy["split"]
    ax.scatter(x[split], nodes[split], s=36, c=rgba[split], edgecolors="k", linewidths=0.5,
               label="split", zorder=3)
    ax.scatter(x[~split], nodes[~split], s=36, facecolors="none", edgecolors=rgba[~split],
               linewidths=1.4, label="stopped", zorder=3)
    ax.set_yscale("log")
    ax.yaxis.set_major_locator(ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(ticker.FuncFormatter(lambda y, _: f"{y:g}"))
    ax.yaxis.set_minor_formatter(ticker.NullFormatter())
    if len(level):
        ax.set_xlim(level.min() - 0.5, level.max() + 0.5)
        ax.set_xticks(np.unique(level) if np.ptp(level) < 12 else
                      np.unique(np.linspace(level.min(), level.max(), 7).round().astype(int)))
        finite = nodes[np.isfinite(nodes) & (nodes > 0)]
        if finite.size:
            ax.set_ylim(finite.min() / 1.6, finite.max() * 1.6)
    ax.set_xlabel("level")
    ax.set_ylabel("partition size (nodes)")
    ax.grid(alpha=0.3)
    marker = dict(marker="o", linestyle="none", markersize=6)
    ax.legend(handles=[Line2D([], [], color="0.45", markeredgecolor="k", label="split", **marker),
                       Line2D([], [], color="0.45", markerfacecolor="none", markeredgewidth=1.4,
                              label="stopped", **marker)],
              fontsize=7, loc="upper right")
    ax.set_title(f"{method}: the tree", fontsize=10)


def theta_figure(case, panel_in=2.6, columns_max=5):
    nodes, truth, runs = case["nodes"], case["truth"], case["runs"]
    trees = [run for run in runs if run["kind"] == "fh" and run["hierarchy"] is not None]
    panels = 1 + len(runs) + len(trees)
    rows = math.ceil(panels / columns_max)
    columns = math.ceil(panels / rows)
    fig, axes = plt.subplots(rows, columns, figsize=(columns * panel_in + 1.0, rows * (panel_in + 0.3) + 0.6),
                             squeeze=False, constrained_layout=True)
    axes = axes.ravel()
    cmap, norm = theta_colours()
    projection = principal_projection(nodes)
    # Marker diameter ~ 1.3 x the spacing of N points spread over the panel's drawn area.
    area_pt2 = (panel_in * 0.8 * 72.0) ** 2 * 0.6
    size = float(np.clip(1.7 * area_pt2 / len(nodes), 0.5, 60.0))
    infarct = float(np.mean(truth >= TRUTH_THRESHOLD)) if len(truth) else math.nan
    theta_panel(axes[0], projection, truth, size, cmap, norm, f"truth\ninfarct {100 * infarct:.0f} % of nodes")
    for k, run in enumerate(runs, start=1):
        title = f"{run['method']}\nDice {number(run['dice'])}"
        if run["theta"] is None:
            theta_panel(axes[k], projection, np.full(len(nodes), np.nan), size, cmap, norm, title)
            axes[k].text(0.5, 0.5, "no estimate", transform=axes[k].transAxes, ha="center",
                         va="center", fontsize=9, color="0.3")
        else:
            theta_panel(axes[k], projection, run["theta"], size, cmap, norm, title)
    for k, run in enumerate(trees, start=1 + len(runs)):
        hierarchy_panel(axes[k], run["hierarchy"], cmap, norm, run["method"])
    for ax in axes[panels:]:
        ax.set_visible(False)
    fig.colorbar(cm.ScalarMappable(norm=norm, cmap=cmap), ax=list(axes[:panels]), shrink=0.8,
                 label="θ (0.15 healthy, 0.5 infarct)")
    title = f"case {case['case']}: heart {case['heart']}"
    if case["segments"]:
        title += f", segments {case['segments'].replace(',', ', ')}"
    if case["vae_dice"] is not None and math.isfinite(case["vae_dice"]):
        title += f"; VAE reconstruction Dice {case['vae_dice']:.2f}"
    fig.suptitle(title, fontsize=11)
    return fig


# ---- the command --------------------------------------------------------------------------------

def output_folder(path):
    if os.path.exists(path) and not os.path.isdir(path):
        raise PlotError(path, "is a file, not a folder")
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as error:
        raise PlotError(path, f"cannot create the folder: {error.strerror or error}")


def file_name(case):
    return "study_theta_" + case.replace(os.sep, "_") + ".png"


def main(argv=None):
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", metavar="DIR", help="output folder of `cardiobo experiment`")
    parser.add_argument("--cases", nargs="+", metavar="ID",
                        help=f"cases to draw theta for (default: the first {DEFAULT_CASES} of results.csv)")
    parser.add_argument("--output-dir", metavar="OUT", help="where the PNGs go (default: DIR)")
    parser.add_argument("--dpi", type=int, default=120, help="resolution (default: %(default)s)")
    args = parser.parse_args(argv)
    try:
        if not os.path.exists(args.folder):
            raise PlotError(args.folder, "no such folder")
        if not os.path.isdir(args.folder):
            raise PlotError(args.folder, "is not a folder (expected the output folder of cardiobo experiment)")
        csv_path = os.path.join(args.folder, CSV_NAME)
        h5_path = os.path.join(args.folder, H5_NAME)
        rows = read_csv(csv_path)
        all_cases = first_appearance(row["case"] for row in rows)
        cases = args.cases if args.cases else all_cases[:DEFAULT_CASES]
        for case in cases:
            if case not in all_cases:
                raise PlotError(csv_path, f"no case '{case}' (cases: {', '.join(all_cases)})")
        cases = first_appearance(cases)
        methods = first_appearance(row["method"] for row in rows)
        study, finished, case_data = read_results(h5_path, cases, methods)
        summary = method_summary(rows, finished)
        name = study or os.path.basename(os.path.normpath(args.folder))
        out = args.output_dir if args.output_dir else args.folder
        output_folder(out)
        title = f"study {name}: {len(methods)} methods over {len(all_cases)} cases (mean ± sd)"
        written = [(lambda: metrics_figure(summary, title), os.path.join(out, "study_metrics.png"))]
        for case in case_data:
            written.append((lambda case=case: theta_figure(case), os.path.join(out, file_name(case["case"]))))
        for make, output in written:  # one figure in memory at a time
            save_png(make(), output, args.dpi)
            print(output, flush=True)
    except PlotError as error:
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
