#!/usr/bin/python3
"""Plots a VAE's latent space (the paper's Fig. 5) and the maps its decoder draws on a latent grid.

From a codes file (`cardiobo encode vae.h5 train.h5 -o codes.h5`): the encoder means mu of the
training samples, coloured by infarct size (fraction of the heart's nodes) and by dominant AHA
segment (1-17, 18 = RV). With --vae, the Post-K component means of /priors/postk are marked.
A theta-file codes file has no sample metadata: its codes are drawn in one colour.

With --maps MAPS.png (needs --vae and --heart): a G x G grid of latent points over the codes'
range (or --range R: [-R, R]), each decoded to theta by this script's own NumPy decoder (an
independent re-implementation from the weights in vae.h5; tests/python/test_plot_latent.py checks
it against `cardiobo encode`/`decode`), drawn on the heart's node cloud seen from the front
(anterior view: the patient's right on the left). For d > 2 the grid spans latent dimensions 1
and 2 (--dims I,J to choose others); the other coordinates are 0, the isotropic prior's mean.

Usage:
  /usr/bin/python3 tools/plot_latent.py codes.h5 --vae vae.h5 -o latent.png
  /usr/bin/python3 tools/plot_latent.py codes.h5 --vae vae.h5 --heart heart.h5 --maps maps.png -o latent.png

Errors are one line "plot_latent.py: FILE: problem" on stderr and exit code 1. PNGs are written
to NAME.tmp.png first and renamed onto NAME.png, so a failed run leaves no partial figure.
(/usr/bin/python3 because it is the interpreter with Debian's python3-h5py and matplotlib.)
"""

import argparse
import os
import sys

try:
    import h5py  # noqa: F401  (read by cardiobo_files; checked here for the one-line message)
    import numpy as np
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import colors
except ImportError as error:
    print(f"plot_latent.py: {error} (run with /usr/bin/python3, which has h5py and matplotlib)",
          file=sys.stderr)
    sys.exit(1)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cardiobo_files import PlotError, dataset, open_cardiobo, save_png, text  # noqa: E402

PROG = "plot_latent.py"
CODES_SCHEMA = "cardiobo.codes"
VAE_SCHEMA = "cardiobo.vae"
HEART_SCHEMA = "cardiobo.heart"
# The order of vae_layers() in include/cardiobo/learning/vae.hpp; the first three are the encoder.
LAYER_NAMES = ("encoder_1", "encoder_2", "encoder_head", "decoder_1", "decoder_2", "decoder_output")
SEGMENTS = 18


# ---- the VAE in NumPy ---------------------------------------------------------------------------

def forward(x, layers):
    """x through layers [(W, b, activation), ...]: y = act(x W + b) each. In float64 from the float32
    weights: an independent evaluation, not a copy of cardiobo's float32 arithmetic (the test bounds
    the difference by float32 rounding)."""
    y = np.asarray(x, dtype=np.float64)
    for weights, bias, activation in layers:
        y = y @ weights.astype(np.float64) + bias.astype(np.float64)
        if activation == "sigmoid":
            y = 0.5 * (1.0 + np.tanh(0.5 * y))  # = 1/(1 + e^-y) without overflow
        elif activation == "elu":
            y = np.where(y > 0.0, y, np.expm1(np.minimum(y, 0.0)))
        elif activation == "softplus":
            y = np.logaddexp(0.0, y)
    return y


class Vae:
    """A trained VAE read from a cardiobo.vae file: the layers as (W, b, activation) with W of
    shape inputs x outputs, sliced from the flat float32 /parameters by the /layers attributes."""

    def __init__(self, path):
        f, _ = open_cardiobo(path, (VAE_SCHEMA,))
        with f:
            parameters = dataset(f, path, "/parameters")
            if parameters.dtype != np.float32 or parameters.ndim != 1:
                raise PlotError(path, "/parameters: expected a 1-D float32 dataset")
            if not np.all(np.isfinite(parameters)):
                raise PlotError(path, "/parameters: holds NaN or infinite values")
            arch = f["architecture"].attrs
            self.inputs, self.latent = int(arch["inputs"]), int(arch["latent"])
            self.likelihood = text(arch["likelihood"])
            norm = f["normalisation"].attrs
            self.theta_healthy = float(norm["theta_healthy"])
            self.theta_infarct = float(norm["theta_infarct"])
            self.layers = []
            for name in LAYER_NAMES:
                group = f"/layers/{name}"
                if group.lstrip("/") not in f:
                    raise PlotError(path, f"missing group {group}")
                a = f[group].attrs
                n_in, n_out = int(a["inputs"]), int(a["outputs"])
                w0, b0 = int(a["weight_offset"]), int(a["bias_offset"])
                if b0 != w0 + n_in * n_out or b0 + n_out > parameters.size:
                    raise PlotError(path, f"{group}: offsets do not fit /parameters")
                weights = parameters[w0:w0 + n_in * n_out].reshape(n_in, n_out)  # row-major
                self.layers.append((weights, parameters[b0:b0 + n_out], text(a["activation"])))
            self.postk_means = (dataset(f, path, "/priors/postk/means")
                                if "priors/postk/means" in f else None)

    def encode(self, x):
        """mu and log sigma^2 (samples x d) of x = (theta - healthy)/(infarct - healthy)."""
        head = forward(x, self.layers[:3])
        return head[:, :self.latent], head[:, self.latent:]

    def decode(self, z):
        """The decoder mean x-hat (samples x N): logistic(logits) for Bernoulli."""
        out = forward(z, self.layers[3:])
        return 0.5 * (1.0 + np.tanh(0.5 * out)) if self.likelihood == "bernoulli" else out

    def to_theta(self, x):
        return self.theta_healthy + x * (self.theta_infarct - self.theta_healthy)


# ---- figures ------------------------------------------------------------------------------------

def read_codes(path):
    f, _ = open_cardiobo(path, (CODES_SCHEMA,))
    with f:
        mean = dataset(f, path, "/codes/mean").astype(float)
        if mean.ndim != 2 or mean.shape[0] < 1:
            raise PlotError(path, f"/codes/mean: shape {list(mean.shape)}, expected samples x d")
        size = dataset(f, path, "/samples/size_fraction") if "samples" in f else None
        segment = dataset(f, path, "/samples/dominant_segment") if "samples" in f else None
    for name, values in (("size_fraction", size), ("dominant_segment", segment)):
        if values is not None and values.shape != (mean.shape[0],):
            raise PlotError(path, f"/samples/{name}: {values.shape[0]} values for "
                                  f"{mean.shape[0]} codes")
    return mean, size, segment


def parse_dims(text_dims, d):
    try:
        i, j = (int(v) - 1 for v in text_dims.split(","))
    except ValueError:
        raise PlotError("--dims", f"'{text_dims}': expected two indices like 1,2")
    if not (0 <= i < d and 0 <= j < d and i != j):
        raise PlotError("--dims", f"'{text_dims}': two different indices in 1..{d}")
    return i, j


def latent_figure(mean, size, segment, dims, vae, title):
    i, j = dims
    panels = 2 if size is not None else 1
    fig, axes = plt.subplots(1, panels, figsize=(5.6 * panels, 5.0), squeeze=False)
    # Small points, drawn in a seeded random order so no colour hides another systematically.
    order = np.random.default_rng(0).permutation(mean.shape[0])
    point = dict(s=4, linewidths=0, rasterized=True)
    if size is None:
        axes[0][0].scatter(mean[order, i], mean[order, j], color="tab:blue", **point)
    else:
        ax = axes[0][0]
        sc = ax.scatter(mean[order, i], mean[order, j], c=100.0 * size[order], cmap="viridis", **point)
        fig.colorbar(sc, ax=ax, label="infarct size (% of nodes)")
        ax.set_title("by infarct size")
        ax = axes[0][1]
        cmap = plt.get_cmap("tab20", SEGMENTS)
        norm = colors.BoundaryNorm(np.arange(0.5, SEGMENTS + 1.5), SEGMENTS)
        sc = ax.scatter(mean[order, i], mean[order, j], c=segment[order], cmap=cmap, norm=norm, **point)
        bar = fig.colorbar(sc, ax=ax, ticks=np.arange(1, SEGMENTS + 1), label="dominant segment (18 = RV)")
        bar.ax.tick_params(labelsize=7)
        ax.set_title("by dominant segment")
    for ax in axes[0]:
        if vae is not None and vae.postk_means is not None:
            ax.scatter(vae.postk_means[:, i], vae.postk_means[:, j], marker="x", color="black", s=40,
                       label="Post-K means")
            ax.legend(loc="upper right", fontsize=8, frameon=False)
        ax.set_xlabel(f"$\\mu_{i + 1}$")
        ax.set_ylabel(f"$\\mu_{j + 1}$")
        ax.set_aspect("equal", adjustable="datalim")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return fig


def read_nodes(path, expected):
    f, _ = open_cardiobo(path, (HEART_SCHEMA,))
    with f:
        nodes = dataset(f, path, "/heart/nodes").astype(float)
    if nodes.shape != (expected, 3):
        raise PlotError(path, f"/heart/nodes: shape {list(nodes.shape)}, the VAE has {expected} inputs")
    return nodes


def grid_axis(mean, k, grid, radius):
    if radius is not None:
        return np.linspace(-radius, radius, grid)
    lo, hi = np.percentile(mean[:, k], [1.0, 99.0])
    return np.linspace(lo, hi, grid)


def maps_figure(vae, nodes, mean, dims, grid, radius, title):
    i, j = dims
    axis_i, axis_j = grid_axis(mean, i, grid, radius), grid_axis(mean, j, grid, radius)
    z = np.zeros((grid * grid, vae.latent))
    for r, zj in enumerate(axis_j[::-1]):  # the top row has the largest z_j, as in the scatter
        for c, zi in enumerate(axis_i):
            z[r * grid + c, [i, j]] = zi, zj
    theta = vae.to_theta(vae.decode(z))
    # Anterior view: seen from +y, the patient's right (+x in RAS) is on the image's left; far
    # nodes first, so the near surface is drawn on top.
    order = np.argsort(nodes[:, 1])
    u, v = -nodes[order, 0], nodes[order, 2]
    fig, axes = plt.subplots(grid, grid, figsize=(1.9 * grid + 1.2, 1.9 * grid), squeeze=False)
    norm = colors.Normalize(vae.theta_healthy, vae.theta_infarct)
    size = float(np.clip(2400.0 / len(nodes), 2.0, 12.0))  # dots that tile the panel at any N
    for r in range(grid):
        for c in range(grid):
            ax = axes[r][c]
            sc = ax.scatter(u, v, c=theta[r * grid + c, order], cmap="Reds", norm=norm, s=size, linewidths=0)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            if r == grid - 1:
                ax.set_xlabel(f"$z_{i + 1}$ = {axis_i[c]:.2g}", fontsize=8)
            if c == 0:
                ax.set_ylabel(f"$z_{j + 1}$ = {axis_j[::-1][r]:.2g}", fontsize=8)
    fig.colorbar(sc, ax=axes, shrink=0.6, label="decoded θ")
    fig.suptitle(title, fontsize=11)
    return fig


def main(argv=None):
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n")[0])
    parser.add_argument("codes", help="codes file (cardiobo encode)")
    parser.add_argument("-o", "--output", required=True, help="latent-space figure (PNG)")
    parser.add_argument("--vae", help="VAE file: marks the Post-K means; needed for --maps")
    parser.add_argument("--heart", help="heart file the VAE was trained for; needed for --maps")
    parser.add_argument("--maps", help="decoded maps on a latent grid (PNG)")
    parser.add_argument("--grid", type=int, default=5, help="grid points per axis (default 5)")
    parser.add_argument("--range", type=float, dest="radius",
                        help="grid over [-R, R] (default: the codes' 1st-99th percentiles)")
    parser.add_argument("--dims", default="1,2", help="latent dimensions to draw (default 1,2)")
    parser.add_argument("--dpi", type=int, default=120)
    args = parser.parse_args(argv)
    try:
        if args.maps and not (args.vae and args.heart):
            raise PlotError("--maps", "needs --vae and --heart")
        if args.grid < 2:
            raise PlotError("--grid", f"{args.grid}: at least 2")
        mean, size, segment = read_codes(args.codes)
        vae = Vae(args.vae) if args.vae else None
        if vae is not None and vae.latent != mean.shape[1]:
            raise PlotError(args.vae, f"latent dimension {vae.latent}, the codes have {mean.shape[1]}")
        d = mean.shape[1]
        dims = parse_dims(args.dims, d) if d > 1 else (0, 0)
        if d == 1 and args.maps:
            raise PlotError("--maps", "needs a latent space of d >= 2")
        if d == 1:
            mean = np.column_stack([mean, np.zeros(len(mean))])
            dims = (0, 1)
        title = f"{os.path.basename(args.codes)}: {len(mean)} codes, d = {d}"
        figures = [(latent_figure(mean, size, segment, dims, vae, title), args.output)]
        if args.maps:
            nodes = read_nodes(args.heart, vae.inputs)
            figures.append((maps_figure(vae, nodes, mean, dims, args.grid, args.radius,
                                        f"{os.path.basename(args.vae)}: decoded θ on a latent grid"), args.maps))
        for fig, output in figures:
            save_png(fig, output, args.dpi)
    except PlotError as error:
        print(f"{PROG}: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
