#!/usr/bin/python3
"""Plots a cardiobo estimate (cardiobo.estimate): convergence and, for d = 2, the search (Fig. 4 of
Dhamala et al., MICCAI 2018).

Convergence: the best objective f+ = max f(z) so far against the number of model evaluations
(/trace/best_value), each evaluation as a dot, the initial design marked off.

--vae VAE.h5 --search SEARCH.png (d = 2 only): two panels over the latent box [-4, 4]^2.
Left: the evaluated points over the density of the prior the acquisition used (Post-1 for
ei-post1, the Post-K mixture for ei-postK, N(0, I) otherwise, from the VAE file's /priors),
numbered in evaluation order, the best one starred. Right: the GP posterior mean of f from the
stored points and the last iteration's hyperparameters (/trace/hyperparameters: log s^2,
log l_1..l_d, log sigma_n^2 of the standardised objective), computed here in NumPy with the
Matérn-5/2 kernel of docs/bayes-opt.md (k = s^2 (1 + sqrt5 r + 5r^2/3) exp(-sqrt5 r),
r^2 = sum (z_d - z'_d)^2 / l_d^2), the objective standardised by its mean and sample standard
deviation as src/core/gp.cpp does.

Usage:
  /usr/bin/python3 tools/plot_bo.py est.h5 -o convergence.png
  /usr/bin/python3 tools/plot_bo.py est.h5 -o convergence.png --vae vae.h5 --search search.png

Errors are one line "plot_bo.py: FILE: problem" on stderr and exit code 1. Each PNG is written to
NAME.tmp.png first and renamed onto NAME.png, so a failed run leaves no partial figure.
(/usr/bin/python3 because it is the interpreter with Debian's python3-h5py and matplotlib.)
"""

import argparse
import os
import sys

try:
    import numpy as np
    from cardiobo_files import PlotError, dataset, open_cardiobo, plt, save_png, text  # beside this script
except ImportError as error:
    print(f"plot_bo.py: {error} (run with /usr/bin/python3, which has h5py and matplotlib)",
          file=sys.stderr)
    sys.exit(1)

PROG = "plot_bo.py"
ESTIMATE_SCHEMA = "cardiobo.estimate"
VAE_SCHEMA = "cardiobo.vae"
BOX = 4.0  # the latent box [-4, 4]^d (docs/estimate.md)


def read_estimate(path):
    f, _ = open_cardiobo(path, (ESTIMATE_SCHEMA,))
    with f:
        trace = {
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
    """Posterior mean of f at grid rows: zero-mean GP on standardised y (src/core/gp.cpp)."""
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


def convergence_figure(trace, title):
    n = len(trace["values"])
    evaluations = np.arange(1, n + 1)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    initial = trace["iteration"] == 0
    ax.plot(evaluations[initial], trace["values"][initial], "o", ms=3, color="0.6", label="initial design")
    ax.plot(evaluations[~initial], trace["values"][~initial], "o", ms=3, color="C0", alpha=0.6,
            label="BO proposals")
    ax.step(evaluations, trace["best"], where="post", color="C3", lw=2, label="best so far")
    ax.set_xlabel("model evaluations")
    ax.set_ylabel(r"$f(z) = -\|Y_{meas} - Y(\theta(z))\|_F^2$ (mV$^2$)")
    finite = trace["values"][np.isfinite(trace["values"])]
    if finite.size and finite.min() < 0.0:
        ax.set_yscale("symlog", linthresh=max(1e-3, abs(trace["best"][-1])))
    ax.set_title(title)
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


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
    parser.add_argument("estimate", help="estimate file (cardiobo estimate)")
    parser.add_argument("-o", "--output", required=True, help="convergence figure (PNG)")
    parser.add_argument("--vae", help="VAE file of the estimate: the prior density for --search")
    parser.add_argument("--search", help="points over the prior and the GP mean, d = 2 (PNG)")
    parser.add_argument("--dpi", type=int, default=120)
    args = parser.parse_args(argv)
    try:
        if args.search and not args.vae:
            raise PlotError("--search", "needs --vae")
        trace = read_estimate(args.estimate)
        d = trace["points"].shape[1]
        title = f"{os.path.basename(args.estimate)}: {trace['acquisition']}, {len(trace['values'])} evaluations"
        if trace["dice"] is not None:
            title += f", Dice {trace['dice']:.2f}"
        figures = [(convergence_figure(trace, title), args.output)]
        if args.search:
            if d != 2:
                raise PlotError(args.estimate, f"--search draws d = 2 latent spaces, this one has d = {d}")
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
