#!/usr/bin/python3
"""Plots the ECG of one field of a cardiobo simulation file, optionally over a second one.

--leads 12 (default) draws the standard 12 leads (/fields/B/ecg12, mV) in the paper layout
(columns I-III, aVR-aVF, V1-V3, V4-V6), all panels on one scale, with ms and mV axes.
--leads 120 draws every body-surface electrode (/fields/B/ecg, mV) as a small panel, arranged
by name: A01.. (anterior grid, seen from the front, row by row from the top, the patient's
right on the left), P01.. (posterior grid, seen from behind, the patient's left on the left),
then RA, LA, LL and any other names. All panels share one scale, given by the scale bar.
The grid is 7 x 12 anterior and 3 x 11 posterior (the geometry defaults) when the names fit it;
--heart HEART.h5 reads the rows from that file's /electrodes/positions instead, and names that
fit neither are laid out in a near-square grid.

--compare SIM2.h5 (with --compare-field B2) overlays a second file's field, matched to the first
by lead or electrode name; --compare-field alone compares two fields of the same file.
--measured M.h5 is --compare with the legend "measured": a measurement file (cardiobo.ecg, from
`cardiobo synth` or `cardiobo ecg import`; --leads 12 needs its /ecg12) or a simulation. Each
file is drawn against its own sampling instants; leads a measurement lacks are drawn for the
first file alone.

Usage:
  /usr/bin/python3 tools/plot_ecg.py sim.h5 --field 0 --compare-field 1 -o ecg12.png
  /usr/bin/python3 tools/plot_ecg.py sim.h5 --leads 120 -o ecg120.png
  /usr/bin/python3 tools/plot_ecg.py fit.h5 --measured measured.h5 -o fit.png
  (fit.h5 from `cardiobo simulate heart.h5 --theta est.h5 -o fit.h5`)

Errors are one line "plot_ecg.py: FILE: problem" on stderr and exit code 1. The PNG is written
to NAME.tmp.png first and renamed onto NAME.png, so a failed run leaves no partial figure.
(/usr/bin/python3 because it is the interpreter with Debian's python3-h5py and matplotlib.)
"""

import argparse
import math
import os
import re
import sys

try:
    import h5py  # noqa: F401  (read by cardiobo_files; checked here for the one-line message)
    import numpy as np
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
except ImportError as error:
    print(f"plot_ecg.py: {error} (run with /usr/bin/python3, which has h5py and matplotlib)",
          file=sys.stderr)
    sys.exit(1)

PROG = "plot_ecg.py"
SIMULATION_SCHEMA = "cardiobo.simulation"
# A measurement (synth, ecg import) holds one ECG: /ecg, /ecg12, /times_ms and their names at the
# top level, in place of a simulation's /fields/B/... and /ecg/... .
MEASUREMENT_SCHEMA = "cardiobo.ecg"
ECG_SCHEMAS = (SIMULATION_SCHEMA, MEASUREMENT_SCHEMA)
HEART_SCHEMA = "cardiobo.heart"

# Paper layout: 3 rows x 4 columns, read down each column.
LAYOUT_12 = [["I", "aVR", "V1", "V4"], ["II", "aVL", "V2", "V5"], ["III", "aVF", "V3", "V6"]]
# Geometry defaults (configs: electrodes.anterior_rows/columns, posterior_rows/columns).
DEFAULT_GRID = {"A": (7, 12), "P": (3, 11)}
LIMB_NAMES = ("RA", "LA", "LL")
from cardiobo_files import PlotError, dataset, open_cardiobo, save_png, text  # noqa: E402  (beside this script)

STYLE = {
    "primary": dict(color="tab:blue", lw=1.2, zorder=3),
    "compare": dict(color="tab:red", lw=1.0, zorder=2),
    "measured": dict(color="black", lw=1.0, zorder=2),
}


def strings(f, path, name):
    values = dataset(f, path, name)
    if np.asarray(values).dtype.kind not in "OU":
        raise PlotError(path, f"{name} is not a string dataset")
    return [str(s) for s in values]


class Trace:
    """One field's ECG: times (T), values (T x K) and the K lead or electrode names."""

    def __init__(self, path, field, leads, role, label):
        self.path, self.field, self.role = path, field, role
        f, schema = open_cardiobo(path, ECG_SCHEMAS)
        with f:
            if schema == MEASUREMENT_SCHEMA:
                self.read_measurement(f, path, field, leads)
            else:
                self.read_simulation(f, path, field, leads)
        self.column = {name: k for k, name in enumerate(self.names)}
        self.label = label or (os.path.basename(path) if schema == MEASUREMENT_SCHEMA
                               else f"{os.path.basename(path)} field {field}")

    def read_measurement(self, f, path, field, leads):
        if field != 0:
            raise PlotError(path, f"field {field} out of range (a measurement holds one ECG: 0)")
        if leads == 12 and "ecg12" not in f:
            raise PlotError(path, "no /ecg12 (a limb or V electrode was not recorded); "
                                  "draw --leads 120")
        self.times_ms = dataset(f, path, "/times_ms").astype(float)
        names_ds, values_ds = ("/leads12_names", "/ecg12") if leads == 12 else ("/electrode_names", "/ecg")
        self.check_and_keep(f, path, names_ds, values_ds, "/times_ms")
        self.units = text(f["ecg"].attrs.get("units", "mV"))

    def check_and_keep(self, f, path, names_ds, values_ds, times_ds):
        if self.times_ms.ndim != 1 or len(self.times_ms) < 2:
            raise PlotError(path, f"{times_ds}: shape {list(self.times_ms.shape)}, "
                                  "expected at least 2 times")
        self.names = strings(f, path, names_ds)
        self.values = dataset(f, path, values_ds).astype(float)
        shape = (len(self.times_ms), len(self.names))
        if self.values.shape != shape:
            raise PlotError(path, f"{values_ds}: shape {list(self.values.shape)}, expected "
                                  f"[{shape[0]} x {shape[1]}] ({times_ds} x {names_ds})")

    def read_simulation(self, f, path, field, leads):
        if "fields" not in f:
            raise PlotError(path, "missing group /fields")
        count = int(f["fields"].attrs.get("count", len(f["fields"])))
        if not 0 <= field < count or str(field) not in f["fields"]:
            last = f"0..{count - 1}" if count > 0 else "none"
            raise PlotError(path, f"field {field} out of range "
                                  f"(the file has {count} fields: {last})")
        self.times_ms = dataset(f, path, "/ecg/times_ms").astype(float)
        names_ds = "/ecg/leads12_names" if leads == 12 else "/ecg/electrode_names"
        values_ds = f"/fields/{field}/" + ("ecg12" if leads == 12 else "ecg")
        self.check_and_keep(f, path, names_ds, values_ds, "/ecg/times_ms")
        self.units = text(f["ecg"].attrs.get("units", "mV"))

    def get(self, name):
        k = self.column.get(name)
        return None if k is None else self.values[:, k]


def shared_limits(traces, names):
    """(t_min, t_max, v_min, v_max) over every drawn trace, with a margin on the values."""
    t0 = min(t.times_ms[0] for t in traces)
    t1 = max(t.times_ms[-1] for t in traces)
    drawn = [t.get(n) for t in traces for n in names if t.get(n) is not None]
    finite = np.concatenate([v[np.isfinite(v)] for v in drawn]) if drawn else np.zeros(1)
    if finite.size == 0:
        finite = np.zeros(1)
    lo, hi = float(finite.min()), float(finite.max())
    lo, hi = min(lo, 0.0), max(hi, 0.0)
    pad = max((hi - lo) * 0.06, 0.05)
    return t0, t1, lo - pad, hi + pad


def nice_step(span, parts):
    """A 1-2-5 step near span/parts."""
    raw = span / parts
    power = 10 ** math.floor(math.log10(raw)) if raw > 0 else 1.0
    return next(m * power for m in (1, 2, 5, 10) if m * power >= raw)


def title_text(traces, leads):
    kind = "12-lead ECG" if leads == 12 else f"{len(traces[0].names)}-lead body-surface ECG"
    parts = [f"{os.path.basename(t.path)} field {t.field}" for t in traces]
    return f"{kind}: " + "  vs  ".join(parts)


def legend_handles(traces):
    return [Line2D([], [], **{k: v for k, v in STYLE[t.role].items() if k != "zorder"},
                   label=t.label) for t in traces]


def plot_12(traces):
    names = traces[0].names
    layout = LAYOUT_12 if all(n in traces[0].column for row in LAYOUT_12 for n in row) else \
        [names[r::3] for r in range(3)]
    flat = [n for row in layout for n in row]
    t0, t1, lo, hi = shared_limits(traces, flat)
    rows, columns = len(layout), max(len(r) for r in layout)
    fig_h = 2.2 * rows + 0.9
    fig, axes = plt.subplots(rows, columns, figsize=(3.3 * columns, fig_h),
                             sharex=True, sharey=True, squeeze=False)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.5 / fig_h, top=1 - 0.45 / fig_h,
                        wspace=0.06, hspace=0.1)
    # Grid lines in the spirit of ECG paper: about 6 per panel, on 1-2-5 steps.
    major_t = nice_step(t1 - t0, 6)
    major_v = nice_step(hi - lo, 6)
    for r, row in enumerate(layout):
        for c in range(columns):
            ax = axes[r][c]
            if c >= len(row):
                ax.set_visible(False)
                continue
            name = row[c]
            ax.axhline(0, color="0.75", lw=0.6, zorder=1)
            for trace in traces:
                values = trace.get(name)
                if values is not None:
                    ax.plot(trace.times_ms, values, **STYLE[trace.role])
            ax.text(0.02, 0.95, name, transform=ax.transAxes, ha="left", va="top",
                    fontsize=11, fontweight="bold")
            ax.set_xticks(np.arange(math.ceil(t0 / major_t) * major_t, t1 + 1e-9, major_t))
            ax.set_yticks(np.arange(math.ceil(lo / major_v) * major_v, hi + 1e-9, major_v))
            ax.grid(True, color="#f2c4c4", lw=0.6)
            ax.set_xlim(t0, t1)
            ax.set_ylim(lo, hi)
            ax.tick_params(labelsize=8)
            if r == rows - 1:
                ax.set_xlabel("time (ms)", fontsize=9)
            if c == 0:
                ax.set_ylabel("mV", fontsize=9)
    fig.suptitle(title_text(traces, 12), fontsize=12, x=0.06, ha="left",
                 y=1 - 0.1 / fig_h, va="top")
    fig.legend(handles=legend_handles(traces), loc="upper right", ncol=len(traces),
               fontsize=9, frameon=False, bbox_to_anchor=(0.995, 1 - 0.04 / fig_h))
    return fig


def grid_rows_from_heart(heart_path):
    """{prefix: [[names of row 0], ...]} from a heart file: a new row where z jumps (> 1 mm)."""
    f, _ = open_cardiobo(heart_path, (HEART_SCHEMA,))
    with f:
        names = strings(f, heart_path, "/electrodes/names")
        positions = dataset(f, heart_path, "/electrodes/positions")
    if positions.shape != (len(names), 3):
        raise PlotError(heart_path, f"/electrodes/positions: shape {list(positions.shape)}, "
                                    f"expected [{len(names)} x 3]")
    rows = {}
    for prefix in DEFAULT_GRID:
        group = sorted(((int(m.group(2)), n, p) for n, p in zip(names, positions)
                        if (m := re.fullmatch(r"([AP])(\d+)", n)) and m.group(1) == prefix))
        out, last_z = [], None
        for _, name, p in group:
            if last_z is None or abs(p[2] - last_z) > 1.0:
                out.append([])
            out[-1].append(name)
            last_z = p[2]
        rows[prefix] = out
    return rows


def grid_rows(names, prefix, heart_rows):
    """Rows of names (None for a gap) for the A or P electrodes among names."""
    numbered = {int(m.group(2)): n for n in names
                if (m := re.fullmatch(r"([AP])(\d+)", n)) and m.group(1) == prefix}
    if not numbered:
        return []
    if heart_rows and heart_rows.get(prefix):
        present = set(names)
        return trim([[n if n in present else None for n in row] for row in heart_rows[prefix]])
    rows, columns = DEFAULT_GRID[prefix]
    if max(numbered) > rows * columns:
        columns = math.ceil(math.sqrt(max(numbered)))
        rows = math.ceil(max(numbered) / columns)
    grid = [[numbered.get(r * columns + c + 1) for c in range(columns)] for r in range(rows)]
    return trim(grid)


def trim(grid):
    """Drops rows without any name and the columns that are empty in every row."""
    grid = [row for row in grid if any(row)]
    used = max((c for row in grid for c, n in enumerate(row) if n), default=-1) + 1
    return [row[:used] for row in grid]


def square_rows(names, columns):
    return [names[k:k + columns] for k in range(0, len(names), columns)]


def plot_120(traces, heart_rows):
    names = traces[0].names
    blocks = []
    anterior = grid_rows(names, "A", heart_rows)
    posterior = grid_rows(names, "P", heart_rows)
    if anterior:
        blocks.append(("anterior, seen from the front (patient's right on the left)", anterior))
    if posterior:
        blocks.append(("posterior, seen from behind (patient's left on the left)", posterior))
    placed = {n for _, rows in blocks for row in rows for n in row if n}
    limbs = [n for n in LIMB_NAMES if n in names]
    width = max([len(r) for _, rows in blocks for r in rows] + [3])
    if limbs:
        blocks.append(("limb electrodes", [limbs]))
    others = [n for n in names if n not in placed and n not in limbs]
    if others:
        if not placed:  # no A/P grid to line up with: a near-square grid of at most 12 columns
            width = max(3, min(12, math.ceil(math.sqrt(len(others)))))
        blocks.append(("other electrodes" if blocks else "electrodes", square_rows(others, width)))

    flat = [n for _, rows in blocks for row in rows for n in row if n]
    t0, t1, lo, hi = shared_limits(traces, flat)
    panel_w, panel_h, header_h, top_h, gap = 1.12, 0.72, 0.3, 0.95, 0.06
    fig_w = max(width * panel_w + 0.3, 8.5)  # room for the title and legend
    fig_h = top_h + sum(header_h + len(rows) * panel_h for _, rows in blocks) + 0.15
    fig = plt.figure(figsize=(fig_w, fig_h))

    def add_axes(x_in, y_top_in):
        return fig.add_axes([x_in / fig_w, (fig_h - y_top_in - panel_h + gap) / fig_h,
                             (panel_w - gap) / fig_w, (panel_h - gap) / fig_h])

    y = top_h
    for heading, rows in blocks:
        fig.text(0.15 / fig_w, 1 - (y + header_h * 0.55) / fig_h, heading, fontsize=10,
                 fontweight="bold", va="center")
        y += header_h
        for row in rows:
            for c, name in enumerate(row):
                if name is None:
                    continue
                ax = add_axes(0.15 + c * panel_w, y)
                ax.axhline(0, color="0.8", lw=0.5, zorder=1)
                for trace in traces:
                    values = trace.get(name)
                    if values is not None:
                        style = dict(STYLE[trace.role])
                        style["lw"] *= 0.7
                        ax.plot(trace.times_ms, values, **style)
                ax.set_xlim(t0, t1)
                ax.set_ylim(lo, hi)
                ax.set_xticks([])
                ax.set_yticks([])
                for spine in ax.spines.values():
                    spine.set_color("0.8")
                ax.text(0.04, 0.94, name, transform=ax.transAxes, ha="left", va="top",
                        fontsize=7, color="0.25")
            y += panel_h

    # Scale bar in a panel-sized box at the top right, on the panels' own limits.
    bar_t, bar_v = nice_step(t1 - t0, 3), nice_step(hi - lo, 3)
    ax = fig.add_axes([(fig_w - 0.15 - panel_w) / fig_w, (fig_h - 0.1 - panel_h) / fig_h,
                       (panel_w - gap) / fig_w, (panel_h - gap) / fig_h])
    ax.set_xlim(t0, t1)
    ax.set_ylim(lo, hi)
    ax.axis("off")
    x0, y0 = t0 + 0.15 * (t1 - t0), lo + 0.15 * (hi - lo)
    ax.plot([x0, x0 + bar_t], [y0, y0], color="k", lw=1.5)
    ax.plot([x0, x0], [y0, y0 + bar_v], color="k", lw=1.5)
    ax.text(x0 + bar_t / 2, y0 - 0.03 * (hi - lo), f"{bar_t:g} ms", ha="center", va="top",
            fontsize=7)
    ax.text(x0 - 0.03 * (t1 - t0), y0 + bar_v / 2, f"{bar_v:g} mV", ha="right", va="center",
            fontsize=7, rotation=90)

    fig.text(0.15 / fig_w, 1 - 0.12 / fig_h, title_text(traces, 120), fontsize=12, va="top")
    fig.text(0.15 / fig_w, 1 - 0.45 / fig_h,
             f"every panel {t0:g}–{t1:g} ms, {lo:.2f} to {hi:.2f} mV; "
             f"{traces[0].units}", fontsize=8.5, color="0.3", va="top")
    fig.legend(handles=legend_handles(traces), loc="upper left", ncol=len(traces), fontsize=9,
               frameon=False, bbox_to_anchor=(0.1 / fig_w, 1 - 0.62 / fig_h))
    return fig


def main(argv=None):
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog="\n\n".join(__doc__.split("\n\n")[1:3]))
    parser.add_argument("sim", metavar="SIM.h5", help="simulation file (cardiobo.simulation)")
    parser.add_argument("--field", type=int, default=0, metavar="B",
                        help="field index B of /fields/B (default 0)")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--compare", metavar="SIM2.h5", help="overlay a field of this file")
    group.add_argument("--measured", metavar="MEASURED.h5",
                       help='as --compare, with the legend "measured"')
    parser.add_argument("--compare-field", type=int, metavar="B2",
                        help="field of the compared file (default 0); alone: a second field "
                             "of SIM.h5")
    parser.add_argument("--leads", type=int, choices=(12, 120), default=12,
                        help="12: standard leads; 120: every electrode (default 12)")
    parser.add_argument("--label", help="legend for SIM.h5 (default: 'FILE field B')")
    parser.add_argument("--compare-label", help="legend for the compared file")
    parser.add_argument("--heart", metavar="HEART.h5",
                        help="--leads 120: take the electrode grid rows from this heart file")
    parser.add_argument("--dpi", type=int, default=100, help="resolution (default: %(default)s)")
    parser.add_argument("-o", "--output", required=True, metavar="ECG.png", help="PNG to write")
    args = parser.parse_args(argv)
    try:
        traces = [Trace(args.sim, args.field, args.leads, "primary", args.label)]
        other = args.compare or args.measured
        if other is None and args.compare_field is not None:
            other = args.sim
        if other is not None:
            role = "measured" if args.measured else "compare"
            label = args.compare_label or ("measured" if args.measured else None)
            field = args.compare_field if args.compare_field is not None else 0
            traces.append(Trace(other, field, args.leads, role, label))
            if not any(n in traces[0].column for n in traces[1].names):
                raise PlotError(other, "no lead or electrode name in common with " + args.sim)
        if args.leads == 12:
            fig = plot_12(traces)
        else:
            heart_rows = grid_rows_from_heart(args.heart) if args.heart else None
            fig = plot_120(traces, heart_rows)
        save_png(fig, args.output, args.dpi)
    except PlotError as error:
        print(f"{PROG}: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
