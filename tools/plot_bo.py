#!/usr/bin/python3
"""Plots a cardiobo estimate (cardiobo.estimate) or the runs of a study (cardiobo.study-run):
convergence and, for a d = 2 estimate, the search (Fig. 4 of Dhamala et al., MICCAI 2018).

Convergence: the best objective f+ = max f so far against the number of model evaluations, each
evaluation as a dot. An estimate file gives /trace/best_value, the initial design marked off. A
study-run file (DIR/runs/<case>/<method>.h5 of `cardiobo experiment`, any method: bo-vae, fs or
fh) gives /values, f+ their running maximum, the dots marked by /stage (BO-VAE: initial design
against BO proposals; FH: hierarchy level; FS: all alike). Several files (estimate and study-run
mixed): one figure with each file's f+ as a step line over its dots in one colour, a study run
labelled by its method (and its case where the runs span several), an estimate by its file name
and acquisition.

--vae VAE.h5 --search SEARCH.png (d = 2 only): two panels over the latent box [-4, 4]^2.
Left: the evaluated points over the density of the prior the acquisition used (Post-1 for
ei-post1, the Post-K mixture for ei-postK, N(0, I) otherwise, from the VAE file's /priors),
numbered in evaluation order, the best one starred. Right: the GP posterior mean of f from the
stored points and the last iteration's hyperparameters (/trace/hyperparameters: log s^2,
log l_1..l_d, log sigma_n^2 of the standardised objective), computed here in NumPy with the
Matérn-5/2 kernel of docs/bayes-opt.md (k = s^2 (1 + sqrt5 r + 5r^2/3) exp(-sqrt5 r),
r^2 = sum (z_d - z'_d)^2 / l_d^2), the objective standardised by its mean and sample standard
deviation as src/core/inference/gp.cpp does. --vae and --search read one estimate file: a study-run file
holds no GP trace (nor, for FS and FH, any latent z), so they are refused for it.

Usage:
  /usr/bin/python3 tools/plot_bo.py est.h5 -o convergence.png
  /usr/bin/python3 tools/plot_bo.py est.h5 -o convergence.png --vae vae.h5 --search search.png
  /usr/bin/python3 tools/plot_bo.py study/runs/small-g1/fs.h5 -o fs.png
  /usr/bin/python3 tools/plot_bo.py study/runs/small-g1/*.h5 -o small-g1.png   # overlay

Errors are one line "plot_bo.py: FILE: problem" on stderr and exit code 1. Each PNG is written to
NAME.tmp.png first and renamed onto NAME.png, so a failed run leaves no partial figure.
(/usr/bin/python3 because it is the interpreter with Debian's python3-h5py and matplotlib.)
"""

import argparse
import os
import re
import sys

try:
    import numpy as np
    from cardiobo_files import (STUDY_RUN_SCHEMA, PlotError, dataset, open_cardiobo,  # beside this script
                                plt, read_run, save_png, text)
except ImportError as error:
    print(f"plot_bo.py: {error} (run with /usr/bin/python3, which has h5py and matplotlib)",
          file=sys.stderr)
    sys.exit(1)

PROG = "plot_bo.py"
ESTIMATE_SCHEMA = "cardiobo.estimate"
VAE_SCHEMA = "cardiobo.vae"
BOX = 4.0  # the latent box [-4, 4]^d (docs/estimate.md)


def read_trace(path):
    """The convergence trace of an estimate or a study-run file (see the module docstring)."""
    f, schema = open_cardiobo(path, (ESTIMATE_SCHEMA, STUDY_RUN_SCHEMA))
    if schema == STUDY_RUN_SCHEMA:
        with f:
            return study_run_trace(path, read_run(f, path, "/", method=run_name(path)))
    f.close()
    return read_estimate(path)


def run_name(path):
    """The method name a run file's name gives (<method>.h5, <method>.checkpoint.h5)."""
    name = os.path.basename(path)
    for suffix in (".h5", ".checkpoint"):
        name = name[:-len(suffix)] if name.endswith(suffix) else name
    return name


def study_run_trace(path, run):
    values = run["values"]
    if len(values) == 0:
        raise PlotError(path, "/values: no evaluations")
    stage = run["stage"] if run["stage"] is not None else np.zeros(len(values), int)
    return {
        "schema": STUDY_RUN_SCHEMA, "values": values, "best": np.fmax.accumulate(values),
        "stage": stage, "parameter_count": run["parameter_count"], "method": run["method"], "kind": run["kind"],
        "options": run["options"] or "",
        "case": run["case"],
        "dice": run["dice"], "finished": run["finished"],
    }


def read_estimate(path):
    f, _ = open_cardiobo(path, (ESTIMATE_SCHEMA,))
    with f:
        trace = {
            "schema": ESTIMATE_SCHEMA,
            "points": dataset(f, path, "trace/points").astype(float),
            "values": dataset(f, path, "trace/values").astype(float),
            "best": dataset(f, path, "trace/best_value").astype(float),
            "iteration": dataset(f, path, "trace/iteration").astype(int),
            "hyper": dataset(f, path, "trace/hyperparameters").astype(float),
            "acquisition": text(f["options"].attrs["acquisition"]) if "options" in f else "ei",
            "dice": float(f["metrics"].attrs["dice"]) if "metrics" in f and "dice" in f["metrics"].attrs else None,
        }
    n = len(trace["values"])
    if n == 0:
        raise PlotError(path, "/trace/values: no evaluations")
    if trace["points"].ndim != 2 or trace["points"].shape[0] != n:
        raise PlotError(path, f"/trace/points: shape {trace['points'].shape}, expected ({n}, d)")
    return trace


def read_prior(path, acquisition, d):
    """The mixture (weights, means, covariances) the acquisition used, from /priors."""
    name = {"ei-post1": "post1", "ei-postK": "postk"}.get(acquisition, "isotropic")
    f, _ = open_cardiobo(path, (VAE_SCHEMA,))
    with f:
        group = f"priors/{name}"
        if group not in f:
            raise PlotError(path, f"/{group}: missing (a training checkpoint has no priors)")
        weights = dataset(f, path, group + "/weights").astype(float)
        means = dataset(f, path, group + "/means").astype(float)
        covariances = dataset(f, path, group + "/covariances").astype(float)
    if means.shape[1:] != (d,):
        raise PlotError(path, f"/{group}/means: dimension {means.shape[1:]}, the estimate has d = {d}")
    return name, weights, means, covariances


def mixture_density(grid, weights, means, covariances):
    density = np.zeros(len(grid))
    for w, mu, sigma in zip(weights, means, covariances):
        diff = grid - mu
        solved = np.linalg.solve(sigma, diff.T).T
        norm = w / (2.0 * np.pi * np.sqrt(np.linalg.det(sigma)))
        density += norm * np.exp(-0.5 * np.sum(diff * solved, axis=1))
    return density


def matern52(a, b, length_scales):
    r = np.sqrt(np.maximum(((a[:, None, :] - b[None, :, :]) / length_scales) ** 2, 0.0).sum(axis=2))
    s5r = np.sqrt(5.0) * r
    return (1.0 + s5r + 5.0 * r * r / 3.0) * np.exp(-s5r)


def gp_mean(points, values, hyper, grid):
    """Posterior mean of f at grid rows: zero-mean GP on standardised y (src/core/inference/gp.cpp)."""
    d = points.shape[1]
    signal = np.exp(hyper[0])
    length_scales = np.exp(hyper[1:1 + d])
    noise = np.exp(hyper[1 + d])
    mean = values.mean()
    scale = values.std(ddof=1) if len(values) > 1 else 1.0
    if not np.isfinite(scale) or scale <= 0.0:
        scale = 1.0
    y = (values - mean) / scale
    k = signal * matern52(points, points, length_scales) + noise * np.eye(len(points))
    alpha = np.linalg.solve(k, y)
    return mean + scale * (signal * matern52(grid, points, length_scales)) @ alpha


def evaluation_groups(trace):
    """(mask, label, colour, alpha) of the dots of one trace: what each evaluation was."""
    if trace["schema"] == ESTIMATE_SCHEMA:
        initial = trace["iteration"] == 0
        return [(initial, "initial design", "0.6", 1.0), (~initial, "BO proposals", "C0", 0.6)]
    stage = trace["stage"]
    if trace["kind"] == "bo-vae":
        # A refinement stage (`refine: R`) is the run's last R evaluations, whose parameters are
        # offsets per segment or per bump (K bumps may be as many as z has).
        refine = re.search(r"\brefine=(\d+)", trace.get("options", ""))
        refined = np.zeros(len(stage), bool)
        if refine:
            latent = re.search(r"\bbudget=(\d+)", trace["options"])
            refined[int(latent.group(1)) if latent else len(stage):] = True
        initial = (stage == 0) & ~refined
        basis = "per bump" if "refine_basis=bumps" in trace.get("options", "") else "per segment"
        groups = [(initial, "initial design", "0.6", 1.0), (~initial & ~refined, "BO proposals", "C0", 0.6)]
        return groups + ([(refined, f"refinement ({basis})", "C2", 0.6)] if refined.any() else [])
    if trace["kind"] == "fh" and 1 < len(np.unique(stage)) <= 8:
        levels = np.unique(stage)
        palette = plt.get_cmap("viridis")(np.linspace(0.0, 0.85, len(levels)))
        return [(stage == lv, f"level {lv}", palette[k], 0.8) for k, lv in enumerate(levels)]
    return [(np.ones(len(stage), bool), "evaluations", "C0", 0.6)]


def symlog_if_negative(ax, traces):
    values = np.concatenate([t["values"] for t in traces])
    finite = values[np.isfinite(values)]
    if finite.size and finite.min() < 0.0:
        last = [abs(t["best"][-1]) for t in traces if np.isfinite(t["best"][-1])]
        ax.set_yscale("symlog", linthresh=max([1e-3] + ([min(last)] if last else [])))


def y_label(traces):
    if all(t["schema"] == ESTIMATE_SCHEMA for t in traces):
        return r"$f(z) = -\|Y_{meas} - Y(\theta(z))\|_F^2$ (mV$^2$)"
    return r"$f = -\|Y_{meas} - Y(\theta)\|_F^2$ (mV$^2$)"


def convergence_figure(trace, title):
    n = len(trace["values"])
    evaluations = np.arange(1, n + 1)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for mask, label, colour, alpha in evaluation_groups(trace):
        if mask.any() or trace["schema"] == ESTIMATE_SCHEMA:
            ax.plot(evaluations[mask], trace["values"][mask], "o", ms=3, color=colour, alpha=alpha,
                    label=label)
    ax.step(evaluations, trace["best"], where="post", color="C3", lw=2, label="best so far")
    ax.set_xlabel("model evaluations")
    ax.set_ylabel(y_label([trace]))
    symlog_if_negative(ax, [trace])
    ax.set_title(title)
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def overlay_labels(traces, paths):
    """Legend labels: a study run by its method (with its case where the runs span several
    cases), an estimate by its file name and acquisition; repeats get their file's path."""
    cases = {t["case"] for t in traces if t["schema"] == STUDY_RUN_SCHEMA}
    labels = []
    for trace, path in zip(traces, paths):
        if trace["schema"] == STUDY_RUN_SCHEMA:
            label = trace["method"] + (f", {trace['case']}" if len(cases) > 1 else "")
        else:
            label = f"{os.path.basename(path)}: {trace['acquisition']}"
        labels.append(label)
    return [f"{label} ({path})" if labels.count(label) > 1 else label
            for label, path in zip(labels, paths)]


def overlay_figure(traces, paths, title):
    """Each file's running best as a step line over its evaluations, one colour per file."""
    fig, ax = plt.subplots(figsize=(7.4, 4.4))
    styles = ("-", "--", ":", "-.")
    for k, (trace, label) in enumerate(zip(traces, overlay_labels(traces, paths))):
        colour = f"C{k % 10}"
        evaluations = np.arange(1, len(trace["values"]) + 1)
        ax.plot(evaluations, trace["values"], "o", ms=2.5, color=colour, alpha=0.3)
        ax.step(evaluations, trace["best"], where="post", color=colour, lw=1.8,
                ls=styles[(k // 10) % len(styles)], label=label)
    ax.set_xlabel("model evaluations")
    ax.set_ylabel(y_label(traces))
    symlog_if_negative(ax, traces)
    ax.set_title(title)
    ax.legend(loc="lower right", fontsize=7, title="best so far", title_fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def trace_title(path, trace):
    n = len(trace["values"])
    if trace["schema"] == ESTIMATE_SCHEMA:
        title = f"{os.path.basename(path)}: {trace['acquisition']}, {n} evaluations"
    else:
        title = f"{os.path.basename(path)}: {trace['method']}"
        if trace["kind"] and trace["kind"] != trace["method"]:
            title += f" ({trace['kind']})"
        if trace["case"]:
            title += f", case {trace['case']}"
        title += f", {n} evaluations"
        if trace["finished"] == 0.0:
            title += " (unfinished)"
    if trace["dice"] is not None:
        title += f", Dice {trace['dice']:.2f}"
    return title


def overlay_title(traces):
    runs = [t for t in traces if t["schema"] == STUDY_RUN_SCHEMA]
    cases = list(dict.fromkeys(t["case"] for t in runs if t["case"]))
    title = f"{len(traces)} runs" if len(runs) == len(traces) else f"{len(traces)} files"
    if len(runs) == len(traces) and len(cases) == 1:
        title = f"case {cases[0]}: " + title
    return title


def search_figure(trace, prior, title):
    name, weights, means, covariances = prior
    points, values = trace["points"], trace["values"]
    axis = np.linspace(-BOX, BOX, 121)
    gx, gy = np.meshgrid(axis, axis)
    grid = np.column_stack([gx.ravel(), gy.ravel()])
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.8))
    density = mixture_density(grid, weights, means, covariances).reshape(gx.shape)
    panel = axes[0].contourf(gx, gy, density, levels=20, cmap="Greys")
    fig.colorbar(panel, ax=axes[0], label=f"prior density ({name})")
    axes[0].set_title("evaluated points over the prior")
    finite_rows = np.all(np.isfinite(trace["hyper"]), axis=1)
    if finite_rows.any():
        hyper = trace["hyper"][np.nonzero(finite_rows)[0][-1]]
        mean = gp_mean(points, values, hyper, grid).reshape(gx.shape)
        panel = axes[1].contourf(gx, gy, mean, levels=20, cmap="viridis")
        fig.colorbar(panel, ax=axes[1], label="GP mean of f (mV$^2$)")
        axes[1].set_title("GP posterior mean (final hyperparameters)")
    else:
        axes[1].set_title("no GP (initial design only)")
    best = int(np.argmax(values))
    for ax in axes:
        ax.scatter(points[:, 0], points[:, 1], c=np.arange(len(points)), cmap="autumn", s=14,
                   edgecolors="k", linewidths=0.3, zorder=3)
        ax.plot(points[best, 0], points[best, 1], "*", ms=14, color="C3", mec="k", zorder=4)
        ax.set_xlim(-BOX, BOX)
        ax.set_ylim(-BOX, BOX)
        ax.set_aspect("equal")
        ax.set_xlabel("$z_1$")
        ax.set_ylabel("$z_2$")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def main(argv=None):
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n")[0])
    parser.add_argument("estimate", nargs="+", metavar="FILE",
                        help="estimate file (cardiobo estimate) or study-run file "
                             "(DIR/runs/<case>/<method>.h5 of cardiobo experiment); several: overlay")
    parser.add_argument("-o", "--output", required=True, help="convergence figure (PNG)")
    parser.add_argument("--vae", help="VAE file of the estimate: the prior density for --search")
    parser.add_argument("--search", help="points over the prior and the GP mean, d = 2 (PNG)")
    parser.add_argument("--dpi", type=int, default=120)
    args = parser.parse_args(argv)
    try:
        traces = [read_trace(path) for path in args.estimate]
        latent = [name for name, value in (("--vae", args.vae), ("--search", args.search)) if value]
        for path, trace in zip(args.estimate, traces):
            if latent and trace["schema"] != ESTIMATE_SCHEMA:
                raise PlotError(path, f"{' and '.join(latent)}: a {trace['schema']} file "
                                      f"({trace['method'] or 'unnamed method'}) has no latent trace; "
                                      "only for BO-VAE estimate files")
        if args.search and not args.vae:
            raise PlotError("--search", "needs --vae")
        if args.search and len(traces) > 1:
            raise PlotError("--search", f"draws one estimate file, {len(traces)} given")
        if len(traces) > 1:
            figures = [(overlay_figure(traces, args.estimate, overlay_title(traces)), args.output)]
        else:
            path, trace = args.estimate[0], traces[0]
            title = trace_title(path, trace)
            figures = [(convergence_figure(trace, title), args.output)]
            if args.search:
                d = trace["points"].shape[1]
                if d != 2:
                    raise PlotError(path, f"--search draws d = 2 latent spaces, this one has d = {d}")
                prior = read_prior(args.vae, trace["acquisition"], d)
                figures.append((search_figure(trace, prior, title), args.search))
        for fig, output in figures:
            save_png(fig, output, args.dpi)
    except PlotError as error:
        print(f"{PROG}: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
