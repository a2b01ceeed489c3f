#!/usr/bin/python3
"""Plots a per-node quantity of a cardiobo heart, simulation or study file on the node cloud.

The nodes are drawn as a scatter seen from one or more directions, coloured by the quantity,
with a colour bar. Nodes are drawn far-to-near (painter's order), so each view shows the surface
that faces it. NaN values (a node that never activated or never repolarised) are drawn grey.

Quantities and where they come from:
  activation      /fields/B/activation_ms      simulation file   ms
  repolarisation  /fields/B/repolarisation_ms  simulation file   ms
  theta           /fields/B/theta              simulation file   dimensionless
                  /best/theta                  estimate file (its best θ)
  theta_truth     /truth/theta                 estimate file of a synthetic measurement
  segment         /heart/segment               heart or simulation file, AHA 1-17 + 18 RV
  depth           /heart/depth                 heart file        0 endocardium .. 1 epicardium
  infarct_probability  /uncertainty/infarct_probability  estimate file, or a BO-VAE run of a
                  study's results.h5 (--case --method)  P(infarct) per node, 0 .. 1

A study's results.h5 (cardiobo.experiment, from `cardiobo experiment`) holds every case x method
run of every method alike: with --case ID --method NAME, theta is that run's best estimate
(/cases/ID/methods/NAME/theta), with --method truth the case's truth (/cases/ID/truth_theta),
on the case's heart (/hearts/<heart>/nodes); segment is /hearts/<heart>/segment. --quantity
defaults to theta there. (A run file runs/<case>/<method>.h5 holds no node coordinates: draw its
θ from results.h5.)

Views, in the torso frame RAS (x right, y anterior, z superior); the name is where the viewer
stands: anterior (from +y, the patient's right on the left of the image, as in an anatomical
atlas), posterior (from -y), left (from -x), right (from +x), base (from the base, looking down
the long axis towards the apex) and apex (from the apex). Superior is up in the four side views;
in base and apex views anterior is up. The long axis is /heart@frame_axes when the file has it,
else estimated from the segment labels (basal ring 1-6 minus apex 17). Letters at the edges of
each view give the anatomical direction (R L A P S I).

Usage:
  /usr/bin/python3 tools/plot_field.py sim.h5 --quantity activation --field 0 -o act.png
  /usr/bin/python3 tools/plot_field.py heart.h5 --quantity segment --views anterior,base -o seg.png
  /usr/bin/python3 tools/plot_field.py study/results.h5 --case small-g1 --method fs -o fs.png
  /usr/bin/python3 tools/plot_field.py study/results.h5 --case small-g1 --method truth -o truth.png
  /usr/bin/python3 tools/plot_field.py est.h5 --quantity theta -o est.png
  /usr/bin/python3 tools/plot_field.py est.h5 --quantity infarct_probability -o p.png

Errors are one line "plot_field.py: FILE: problem" on stderr and exit code 1. The PNG is written
to NAME.tmp.png first and renamed onto NAME.png, so a failed run leaves no partial figure.
(/usr/bin/python3 because it is the interpreter with Debian's python3-h5py and matplotlib.)
"""

import argparse
import math
import os
import sys

try:
    import h5py  # noqa: F401  (read by cardiobo_files; checked here for the one-line message)
    import numpy as np
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import colors, cm
except ImportError as error:
    print(f"plot_field.py: {error} (run with /usr/bin/python3, which has h5py and matplotlib)",
          file=sys.stderr)
    sys.exit(1)

PROG = "plot_field.py"
HEART_SCHEMA = "cardiobo.heart"
SIMULATION_SCHEMA = "cardiobo.simulation"
EXPERIMENT_SCHEMA = "cardiobo.experiment"
ESTIMATE_SCHEMA = "cardiobo.estimate"
TRUTH = "truth"  # --method truth: the case's own theta

# Per quantity: dataset path ({b} = field index), the schemas that hold it, colour-bar label,
# colormap, and what a NaN means (for the legend).
QUANTITIES = {
    "activation": ("/fields/{b}/activation_ms", (SIMULATION_SCHEMA,),
                   "activation time (ms)", "turbo_r", "not activated"),
    "repolarisation": ("/fields/{b}/repolarisation_ms", (SIMULATION_SCHEMA,),
                       "repolarisation time (ms)", "turbo_r", "not repolarised"),
    "theta": ("/fields/{b}/theta", (SIMULATION_SCHEMA, EXPERIMENT_SCHEMA, ESTIMATE_SCHEMA),
              "θ (dimensionless; 0.15 healthy)", "magma_r", "no value"),
    "segment": ("/heart/segment", (HEART_SCHEMA, SIMULATION_SCHEMA, EXPERIMENT_SCHEMA, ESTIMATE_SCHEMA),
                "segment (AHA 17 + RV)", None, "no value"),
    "depth": ("/heart/depth", (HEART_SCHEMA,),
              "depth (0 endocardium … 1 epicardium)", "cividis", "no value"),
    "theta_truth": ("/truth/theta", (ESTIMATE_SCHEMA,), "θ truth (dimensionless; 0.15 healthy)", "magma_r",
                    "no value"),
    "infarct_probability": ("/uncertainty/infarct_probability", (ESTIMATE_SCHEMA, EXPERIMENT_SCHEMA),
                            "P(infarct) (posterior over z)", "viridis", "no value"),
}
# An estimate file holds one θ, its best: /best/theta in place of a simulation's /fields/B/theta.
ESTIMATE_DATASETS = {"theta": "/best/theta"}

# AHA 17-segment names (Cerqueira et al., Circulation 105:539-542, 2002); 18 is cardiobo's RV.
SEGMENT_NAMES = [
    "basal anterior", "basal anteroseptal", "basal inferoseptal", "basal inferior",
    "basal inferolateral", "basal anterolateral", "mid anterior", "mid anteroseptal",
    "mid inferoseptal", "mid inferior", "mid inferolateral", "mid anterolateral",
    "apical anterior", "apical septal", "apical inferior", "apical lateral", "apex",
    "RV free wall",
]

from cardiobo_files import (STUDY_RUN_SCHEMA, PlotError, dataset, open_cardiobo,  # noqa: E402
                           read_heart_nodes, read_run, save_png, text)  # (beside this script)

VIEWS = ("anterior", "posterior", "left", "right", "base", "apex")
NAN_GREY = "0.72"


def check_field(f, path, field):
    """Checks the field index against /fields@count and the groups /fields/B."""
    if "fields" not in f:
        raise PlotError(path, "missing group /fields")
    groups = sorted((k for k in f["fields"] if k.isdigit()), key=int)
    count = int(f["fields"].attrs.get("count", len(groups)))
    if not 0 <= field < count or str(field) not in f["fields"]:
        last = f"0..{count - 1}" if count > 0 else "none"
        raise PlotError(path, f"field {field} out of range (the file has {count} fields: {last})")


def long_axis(heart_attrs, nodes, segment):
    """Unit vector apex -> base in torso coordinates (see the module docstring)."""
    if "frame_axes" in heart_attrs and np.size(heart_attrs["frame_axes"]) == 9:
        # Column-major 3x3 A = [x y z]; the heart z axis runs apex -> base (file-formats.md).
        axis = np.asarray(heart_attrs["frame_axes"], float).reshape(3, 3, order="F")[:, 2]
    elif segment is not None and np.any(segment == 17) and np.any((segment >= 1) & (segment <= 6)):
        axis = nodes[(segment >= 1) & (segment <= 6)].mean(0) - nodes[segment == 17].mean(0)
    else:
        # No labels: the direction of largest spread, pointed superior like a real heart's base.
        _, _, vt = np.linalg.svd(nodes - nodes.mean(0), full_matrices=False)
        axis = vt[0] if vt[0][2] >= 0 else -vt[0]
    norm = np.linalg.norm(axis)
    return axis / norm if norm > 0 else np.array([0.0, 0.0, 1.0])


def view_basis(name, axis):
    """(toward_viewer, right, up) unit vectors of a view; right = up x toward_viewer."""
    ex, ey, ez = np.eye(3)
    if name in ("base", "apex"):
        toward = axis if name == "base" else -axis
        up = ey - np.dot(ey, toward) * toward  # anterior up, as far as it is off the axis
        if np.linalg.norm(up) < 1e-6:
            up = ez - np.dot(ez, toward) * toward
        up /= np.linalg.norm(up)
    else:
        toward = {"anterior": ey, "posterior": -ey, "left": -ex, "right": ex}[name]
        up = ez
    return toward, np.cross(up, toward), up


def direction_letters(vector):
    """Anatomical letters for a torso-frame direction: the strongest first, weak parts omitted."""
    letters = (("R", "L"), ("A", "P"), ("S", "I"))
    order = np.argsort(-np.abs(vector))
    out = [letters[k][0 if vector[k] > 0 else 1] for k in order if abs(vector[k]) >= 0.4]
    return "".join(out) or letters[order[0]][0 if vector[order[0]] > 0 else 1]


def node_spacing_mm(heart_attrs, nodes):
    """The lattice spacing (/heart@spacing_mm), else the median nearest-neighbour distance."""
    spacing = heart_attrs.get("spacing_mm")
    if spacing is not None and np.size(spacing) == 1 and float(spacing) > 0:
        return float(spacing)
    if len(nodes) < 2:
        return 1.0
    rng = np.random.default_rng(1)
    sample = nodes[rng.choice(len(nodes), min(len(nodes), 300), replace=False)]
    nearest = []
    for chunk in np.array_split(sample, max(1, len(sample) // 50)):
        d2 = ((chunk[:, None, :] - nodes[None, :, :]) ** 2).sum(-1)
        d2[d2 == 0] = np.inf
        nearest.append(np.sqrt(d2.min(1)))
    d = np.concatenate(nearest)
    d = d[np.isfinite(d)]
    return float(np.median(d)) if len(d) else 1.0


def load(args):
    """Reads nodes and the quantity; returns a dict with everything the figure needs."""
    path = args.input
    dataset_name, schemas, label, cmap, nan_meaning = QUANTITIES[args.quantity]
    f, schema = open_cardiobo(path, (HEART_SCHEMA, SIMULATION_SCHEMA, EXPERIMENT_SCHEMA,
                                     STUDY_RUN_SCHEMA, ESTIMATE_SCHEMA))
    with f:
        if schema == STUDY_RUN_SCHEMA:
            case = text(f.attrs.get("case", "CASE"))
            method = text(f.attrs.get("method", "METHOD"))
            raise PlotError(path, f"a '{schema}' file holds no heart nodes: draw its θ from the "
                                  f"study's results.h5 --case {case} --method {method}")
        if schema not in schemas:
            raise PlotError(path, f"--quantity {args.quantity} needs a file with schema " +
                            " or ".join(f"'{s}'" for s in schemas) + f", this is '{schema}'")
        if schema == EXPERIMENT_SCHEMA:
            return load_experiment(args, f, path)
        if args.case is not None or args.method is not None:
            raise PlotError(path, f"--case and --method are for a study's results.h5 "
                                  f"('{EXPERIMENT_SCHEMA}'), this is '{schema}'")
        nodes = dataset(f, path, "/heart/nodes", (None, 3)).astype(float)
        n = len(nodes)
        if n == 0:
            raise PlotError(path, "/heart/nodes is empty")
        if not np.all(np.isfinite(nodes)):
            raise PlotError(path, "/heart/nodes holds NaN or Inf")
        segment = (dataset(f, path, "/heart/segment", (n,)).astype(int)
                   if "heart/segment" in f else None)
        title_field = ""
        if schema == ESTIMATE_SCHEMA:
            dataset_name = ESTIMATE_DATASETS.get(args.quantity, dataset_name)
            title_field = ", best estimate" if args.quantity == "theta" else ""
        if dataset_name.startswith("/fields/"):
            check_field(f, path, args.field)
            dataset_name = dataset_name.format(b=args.field)
            title_field = f", field {args.field}"
        values = dataset(f, path, dataset_name, (n,)).astype(float)
        if args.quantity == "segment" and np.any((values < 1) | (values > 18)):
            bad = int(np.flatnonzero((values < 1) | (values > 18))[0])
            raise PlotError(path, f"/heart/segment: entry {bad} = {values[bad]:g} outside [1, 18]")
        name = text(f["meta"].attrs.get("name", f["meta"].attrs.get("heart", "")))
        return {
            "nodes": nodes, "values": values, "axis": long_axis(f["heart"].attrs, nodes, segment),
            "spacing_mm": node_spacing_mm(f["heart"].attrs, nodes), "label": label, "cmap": cmap,
            "nan_meaning": nan_meaning, "dataset": dataset_name,
            "title": f"{os.path.basename(path)}" + (f" ({name})" if name else "") + title_field,
        }


def load_experiment(args, f, path):
    """load() for results.h5: --case's heart and, for theta, --method's estimate or the truth."""
    _, _, label, cmap, nan_meaning = QUANTITIES[args.quantity]
    cases = sorted(f["cases"]) if isinstance(f.get("cases"), h5py.Group) else []
    if args.case is None:
        raise PlotError(path, "a study's results.h5 needs --case ID (cases: " +
                        (", ".join(cases) or "none") + ")")
    if args.case not in cases:
        raise PlotError(path, f"no case '{args.case}' (cases: {', '.join(cases) or 'none'})")
    case_name = f"/cases/{args.case}"
    case = f[case_name]
    methods = sorted(case["methods"]) if isinstance(case.get("methods"), h5py.Group) else []
    choices = ", ".join(methods + [TRUTH])
    if args.method is None and args.quantity in ("theta", "infarct_probability"):
        raise PlotError(path, f"--quantity {args.quantity} of a study's results.h5 needs --method NAME "
                              f"(case '{args.case}': {choices})")
    if args.quantity == "infarct_probability" and args.method == TRUTH:
        raise PlotError(path, "--quantity infarct_probability is a method's; the truth has none")
    if args.method is not None and args.method != TRUTH and args.method not in methods:
        raise PlotError(path, f"case '{args.case}' has no method '{args.method}' ({choices})")
    if "heart" not in case.attrs:
        raise PlotError(path, f"{case_name}: missing attribute heart")
    heart = text(case.attrs["heart"])
    nodes, segment = read_heart_nodes(f, path, heart)
    n = len(nodes)
    title = f"{os.path.basename(path)} (case {args.case}, heart {heart}"
    if args.quantity == "segment":
        if segment is None:
            raise PlotError(path, f"missing dataset /hearts/{heart}/segment")
        values, dataset_name = segment.astype(float), f"/hearts/{heart}/segment"
        if np.any((values < 1) | (values > 18)):
            bad = int(np.flatnonzero((values < 1) | (values > 18))[0])
            raise PlotError(path, f"{dataset_name}: entry {bad} = {values[bad]:g} outside [1, 18]")
    elif args.method == TRUTH:
        dataset_name = f"{case_name}/truth_theta"
        values = dataset(f, path, dataset_name, (n,)).astype(float)
        title += ", truth"
    else:
        run_name = f"{case_name}/methods/{args.method}"
        run = read_run(f, path, run_name, method=args.method, nodes=n, evaluations=False)
        if run["theta"] is None:
            raise PlotError(path, f"{run_name} has no theta (the run made no evaluation)")
        dataset_name, values = f"{run_name}/theta", run["theta"]
        if args.quantity == "infarct_probability":
            dataset_name = f"{run_name}/uncertainty/infarct_probability"
            if dataset_name.lstrip("/") not in f:
                raise PlotError(path, f"{run_name} has no uncertainty/infarct_probability (BO-VAE runs "
                                      "have one once finished; FS and FH have none)")
            values = dataset(f, path, dataset_name, (n,)).astype(float)
        title += f", {run['method']}" + (f" ({run['kind']})" if run["kind"] and run["kind"] != run["method"] else "")
        if run["dice"] is not None and np.isfinite(run["dice"]):
            title += f", Dice {run['dice']:.2f}"
        if run["finished"] == 0.0:
            title += ", unfinished"
    heart_attrs = f[f"hearts/{heart}"].attrs
    return {
        "nodes": nodes, "values": values, "axis": long_axis(heart_attrs, nodes, segment),
        "spacing_mm": node_spacing_mm(heart_attrs, nodes), "label": label, "cmap": cmap,
        "nan_meaning": nan_meaning, "dataset": dataset_name, "title": title + ")",
    }


def colour_scale(args, data):
    """(colormap, norm, colour-bar ticks, tick labels) for the quantity."""
    values = data["values"]
    if args.quantity == "segment":
        # tab20 without its two greys (grey is kept for NaN): the dark shades for 1-9 and the
        # light ones for 10-18: the two shades of a hue go to segments n and n+9, far apart.
        tab20 = plt.get_cmap("tab20").colors
        dark = [tab20[i] for i in range(0, 20, 2) if i != 14]
        light = [tab20[i] for i in range(1, 20, 2) if i != 15]
        cmap = colors.ListedColormap(dark + light, name="segments18")
        norm = colors.BoundaryNorm(np.arange(0.5, 19.5), cmap.N)
        ticks = np.arange(1, 19)
        return cmap, norm, ticks, [f"{k} {SEGMENT_NAMES[k - 1]}" for k in ticks]
    finite = values[np.isfinite(values)]
    vmin = args.vmin if args.vmin is not None else (finite.min() if len(finite) else 0.0)
    vmax = args.vmax if args.vmax is not None else (finite.max() if len(finite) else 1.0)
    if vmax <= vmin:  # a constant field (e.g. healthy θ everywhere): centre it in a small range
        pad = max(abs(vmin) * 0.05, 1e-3)
        vmin, vmax = vmin - pad, vmax + pad
    if args.quantity == "infarct_probability":
        # A probability: the whole [0, 1], so that two maps compare by colour.
        vmin = args.vmin if args.vmin is not None else 0.0
        vmax = args.vmax if args.vmax is not None else 1.0
    cmap = plt.get_cmap(data["cmap"])
    if args.quantity == "theta":
        # magma's ends are near white and near black: keep the middle so both ends read on white.
        cmap = colors.ListedColormap(cmap(np.linspace(0.12, 0.85, 256)), name="theta")
    return cmap, colors.Normalize(vmin, vmax), None, None


def parse_views(path_for_errors, text_views):
    views = [v.strip() for v in text_views.split(",") if v.strip()]
    for v in views:
        if v not in VIEWS:
            raise PlotError(path_for_errors, f"--views: unknown view '{v}' "
                                             f"(expected some of {','.join(VIEWS)})")
    if not views:
        raise PlotError(path_for_errors, "--views: no view given")
    return views


def figure(args, data, views):
    nodes, values = data["nodes"], data["values"]
    cmap, norm, ticks, tick_labels = colour_scale(args, data)
    rgba = cmap(norm(np.nan_to_num(values, nan=0.0)))
    missing = ~np.isfinite(values)
    rgba[missing] = colors.to_rgba(NAN_GREY)

    columns = min(len(views), 3)
    rows = math.ceil(len(views) / columns)
    panel_in, top_in, bottom_in = 4.0, 0.7, 0.35
    bar_in = 2.7 if args.quantity == "segment" else 1.4
    fig_w, fig_h = columns * panel_in + bar_in, rows * panel_in + top_in + bottom_in
    fig = plt.figure(figsize=(fig_w, fig_h), dpi=args.dpi)
    fig.suptitle(f"{data['title']}: {data['label']}", fontsize=13, y=1 - 0.15 / fig_h, va="top")

    centre = nodes.mean(0)
    radius = max(float(np.sqrt(((nodes - centre) ** 2).sum(1)).max()), 1e-6) * 1.08
    # Marker diameter ≈ 1.5 node spacings, so the points of a jittered lattice overlap into a
    # skin without holes through which the far side would show.
    axes_in = panel_in * 0.9
    size_pt2 = (1.5 * data["spacing_mm"] / (2 * radius) * 72.0 * axes_in) ** 2

    for k, name in enumerate(views):
        row, col = divmod(k, columns)
        left_in = col * panel_in + (panel_in - axes_in) / 2
        bottom_in_k = fig_h - top_in - (row + 1) * panel_in + 0.05
        ax = fig.add_axes([left_in / fig_w, bottom_in_k / fig_h, axes_in / fig_w, axes_in / fig_h])
        toward, right, up = view_basis(name, data["axis"])
        order = np.argsort(nodes @ toward)  # far first, so the near surface is drawn last
        u, v = (nodes - centre) @ right, (nodes - centre) @ up
        ax.scatter(u[order], v[order], c=rgba[order], s=size_pt2, marker="o",
                   linewidths=0)
        ax.set_xlim(-radius, radius)
        ax.set_ylim(-radius, radius)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        for spine in ax.spines.values():
            spine.set_visible(False)
        ax.set_title(f"{name} view", fontsize=11)
        style = dict(fontsize=10, color="0.35", fontweight="bold", transform=ax.transAxes)
        ax.text(0.0, 0.5, direction_letters(-right), ha="left", va="center", **style)
        ax.text(1.0, 0.5, direction_letters(right), ha="right", va="center", **style)
        ax.text(0.5, 1.0, direction_letters(up), ha="center", va="top", **style)
        ax.text(0.5, 0.0, direction_letters(-up), ha="center", va="bottom", **style)
        # 20 mm scale bar, bottom left.
        x0, y0 = -radius * 0.92, -radius * 0.92
        ax.plot([x0, x0 + 20], [y0, y0], color="0.2", lw=2)
        ax.text(x0 + 10, y0 + radius * 0.03, "20 mm", ha="center", va="bottom", fontsize=8,
                color="0.2")

    bar_ax = fig.add_axes([(columns * panel_in + 0.15) / fig_w, (bottom_in + 0.4) / fig_h,
                           0.22 / fig_w, (fig_h - top_in - bottom_in - 0.8) / fig_h])
    bar = fig.colorbar(cm.ScalarMappable(norm=norm, cmap=cmap), cax=bar_ax)
    if ticks is not None:
        bar.set_ticks(ticks)
        bar.set_ticklabels(tick_labels)
        bar.ax.tick_params(labelsize=8)
    else:
        bar.set_label(data["label"], fontsize=10)
    notes = [f"{len(nodes)} nodes ({data['dataset']})"]
    if missing.any():
        notes.append(f"grey: {data['nan_meaning']} ({int(missing.sum())} nodes)")
    fig.text(0.01, 0.01, ";  ".join(notes), fontsize=8.5, color="0.3", ha="left", va="bottom")
    return fig


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog=PROG, description=__doc__.split("\n\n")[0],
        epilog="Views: " + ", ".join(VIEWS) + ". See the module docstring for the frame.")
    parser.add_argument("input", metavar="FILE.h5",
                        help="heart file (cardiobo.heart), simulation file (cardiobo.simulation) "
                             "or a study's results.h5 (cardiobo.experiment)")
    parser.add_argument("--quantity", choices=sorted(QUANTITIES),
                        help="what to colour the nodes by (required, except with --case/--method: "
                             "default theta)")
    parser.add_argument("--field", type=int, default=0, metavar="B",
                        help="field index B of /fields/B (simulation quantities; default 0)")
    parser.add_argument("--case", metavar="ID", help="results.h5: the case (its heart and truth)")
    parser.add_argument("--method", metavar="NAME",
                        help=f"results.h5: the method whose best estimate θ to draw, or '{TRUTH}'")
    parser.add_argument("--views", default="anterior,posterior,left,right,base",
                        help="comma-separated list of views (default: %(default)s)")
    parser.add_argument("--vmin", type=float, help="colour-scale minimum (default: data minimum)")
    parser.add_argument("--vmax", type=float, help="colour-scale maximum (default: data maximum)")
    parser.add_argument("--dpi", type=int, default=90, help="resolution (default: %(default)s)")
    parser.add_argument("-o", "--output", required=True, metavar="MAP.png", help="PNG to write")
    args = parser.parse_args(argv)
    if args.quantity is None:
        if args.case is None and args.method is None:
            parser.error("the following arguments are required: --quantity")
        args.quantity = "theta"
    try:
        views = parse_views(args.input, args.views)
        data = load(args)
        save_png(figure(args, data, views), args.output, args.dpi)
    except PlotError as error:
        print(f"{PROG}: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
