#!/usr/bin/python3
"""tools/plot_latent.py's NumPy VAE against `cardiobo encode`/`decode`, and its figures.

Needs the built program: test_plot_latent.py CARDIOBO_EXECUTABLE (tests/CMakeLists.txt passes it).
It makes a 300-node heart, 300 region-growing masks, and four tiny VAEs (hidden 32, one epoch,
seed 11): sigmoid, elu and softplus with the Bernoulli likelihood, elu with the Gaussian. For each,
the tool's encoder means and log-variances of every mask, and its decoder means at 7 latent points,
must equal cardiobo's float32 results to within a bound of float32 rounding derived per element:
a dot product of K terms in float32 is within gamma_{K+1} * (|x| |W| + |b|) of the exact value
(Higham, Accuracy and Stability, Thm 3.5; gamma_n = n u / (1 - n u), u = 2^-24), errors already in
x pass through |W|, an activation multiplies them by at most its Lipschitz constant (sigmoid 1/4,
elu and softplus 1) and adds a few u of its own, and storing a result as float32 adds u |y|. A
transposed weight, a wrong offset or another activation is off by orders of magnitude more.

Then: the latent figure (with and without --vae) and the maps figure are PNGs, and bad input
(missing file, wrong schema, --maps without --heart, a heart of another size) fails with one line.

Run: /usr/bin/python3 tests/python/test_plot_latent.py build/bin/cardiobo
"""

import os
import subprocess
import sys
import tempfile
import unittest

try:
    import h5py
    import numpy as np
except ImportError as error:
    print(f"test_plot_latent: {error} (run with /usr/bin/python3, which has h5py)")
    sys.exit(1)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TOOL = os.path.join(ROOT, "tools", "plot_latent.py")
sys.path.insert(0, os.path.join(ROOT, "tools"))
import plot_latent  # noqa: E402

U = 2.0 ** -24
LIPSCHITZ = {"sigmoid": 0.25, "elu": 1.0, "softplus": 1.0, "none": 1.0}
VARIANTS = (("sigmoid", "bernoulli"), ("elu", "bernoulli"), ("softplus", "bernoulli"), ("elu", "gaussian"))
POINTS = ((0.0, 0.0), (0.3, -1.2), (-2.0, 0.5), (1.5, 1.5), (-0.75, -3.0), (4.0, -4.0), (0.125, 2.25))
SEED = 11
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

_folder = None
CARDIOBO = None


def path(name):
    return os.path.join(_folder.name, name)


def cardiobo(*args):
    result = subprocess.run([CARDIOBO, "-q", *args], capture_output=True, text=True, timeout=300)
    if result.returncode != 0:
        raise RuntimeError(f"cardiobo {' '.join(args)} failed:\n{result.stdout}{result.stderr}")


def setUpModule():
    global _folder
    _folder = tempfile.TemporaryDirectory(prefix="cardiobo_latent_test_")
    print(f"seed {SEED}, files in {_folder.name}")
    cardiobo("geometry", "--nodes", "300", "-o", path("heart.h5"))
    cardiobo("geometry", "--nodes", "350", "-o", path("other.h5"))
    cardiobo("dataset", path("heart.h5"), "-o", path("train.h5"), "--samples", "300", "--seed", str(SEED))
    z = ["--z=" + ",".join(repr(v) for v in point) for point in POINTS]
    for activation, likelihood in VARIANTS:
        name = f"{activation}_{likelihood}"
        cardiobo("train", path("heart.h5"), path("train.h5"), "-o", path(f"{name}.h5"), "--hidden", "32",
                 "--epochs", "1", "--batch", "32", "--seed", str(SEED), "--activation", activation,
                 "--likelihood", likelihood)
        cardiobo("encode", path(f"{name}.h5"), path("train.h5"), "-o", path(f"{name}_codes.h5"))
        cardiobo("decode", path("heart.h5"), path(f"{name}.h5"), *z, "-o", path(f"{name}_theta.h5"))


def tearDownModule():
    _folder.cleanup()


def rounding_bound(layers, x, output_logistic):
    """Per-element bound on |float32 forward - exact forward| through layers (see the docstring)."""
    y = np.asarray(x, dtype=np.float64)
    error = np.zeros_like(y)
    for weights, bias, activation in layers:
        w, b = np.abs(weights.astype(np.float64)), np.abs(bias.astype(np.float64))
        n = weights.shape[0] + 1
        gamma = n * U / (1.0 - n * U)
        pre_error = gamma * (np.abs(y) @ w + b) + error @ w
        y = plot_latent.forward(y, [(weights, bias, activation)])
        # The activation's own float32 evaluation (expf/log1pf and two more roundings: 4u), then
        # the float32 result (u).
        error = LIPSCHITZ[activation] * pre_error + 5.0 * U * np.abs(y)
    if output_logistic:  # x̂ = logistic(logit) ∈ (0, 1): slope ≤ 1/4, its own rounding ≤ 4u
        error = 0.25 * error + 4.0 * U
    return error


class NumpyVaeMatchesCardiobo(unittest.TestCase):
    def check(self, found, expected, bound, what):
        excess = np.abs(found - expected) - bound
        worst = np.unravel_index(np.argmax(excess), excess.shape)
        ratio = np.max(np.abs(found - expected) / np.maximum(bound, 1e-300))
        print(f"  {what}: max |difference| {np.max(np.abs(found - expected)):.3g}, "
              f"largest fraction of the bound {ratio:.3g}")
        self.assertLessEqual(excess[worst], 0.0,
                             f"{what}: element {worst}: cardiobo {found[worst]!r}, numpy {expected[worst]!r}, "
                             f"bound {bound[worst]!r}")

    def test_encoder_and_decoder(self):
        with h5py.File(path("train.h5"), "r") as f:
            x = f["masks"][()].astype(np.float64)
        for activation, likelihood in VARIANTS:
            name = f"{activation}_{likelihood}"
            with self.subTest(variant=name):
                print(name)
                vae = plot_latent.Vae(path(f"{name}.h5"))
                mean, log_variance = vae.encode(x)
                with h5py.File(path(f"{name}_codes.h5"), "r") as f:
                    found_mean = f["codes/mean"][()].astype(np.float64)
                    found_log_variance = f["codes/log_variance"][()].astype(np.float64)
                head_bound = rounding_bound(vae.layers[:3], x, False)
                d = vae.latent
                self.check(found_mean, mean, head_bound[:, :d], "encoder mean")
                self.check(found_log_variance, log_variance, head_bound[:, d:], "encoder log variance")

                z = np.array(POINTS, dtype=np.float32).astype(np.float64)
                decoded = vae.decode(z)
                with h5py.File(path(f"{name}_theta.h5"), "r") as f:
                    theta = f["theta"][()]
                found_x = (theta - vae.theta_healthy) / (vae.theta_infarct - vae.theta_healthy)
                bound = rounding_bound(vae.layers[3:], z, likelihood == "bernoulli")
                # θ = 0.15 + 0.35 x̂ and back in float64: a few 1e-16, far below the bound.
                self.check(found_x, decoded, bound + 1e-14, "decoder mean")


class PlotLatentFigures(unittest.TestCase):
    def run_tool(self, *args):
        return subprocess.run([sys.executable, TOOL, *args, "--dpi", "40"], capture_output=True, text=True,
                              timeout=120)

    def assert_png(self, *outputs):
        for output in outputs:
            with open(output, "rb") as f:
                self.assertEqual(f.read(8), PNG_SIGNATURE)
            self.assertFalse(os.path.exists(output[:-4] + ".tmp.png"))

    def test_figures(self):
        codes, vae = path("sigmoid_bernoulli_codes.h5"), path("sigmoid_bernoulli.h5")
        result = self.run_tool(codes, "-o", path("latent_plain.png"))
        self.assertEqual(result.returncode, 0, result.stderr)
        result = self.run_tool(codes, "--vae", vae, "--heart", path("heart.h5"), "--maps", path("maps.png"),
                               "--grid", "3", "-o", path("latent.png"))
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assert_png(path("latent_plain.png"), path("latent.png"), path("maps.png"))

    def assert_error(self, bad, *args):
        output = path("never.png")
        result = self.run_tool(*args, "-o", output)
        self.assertEqual(result.returncode, 1, result.stderr)
        lines = result.stderr.splitlines()
        self.assertEqual(len(lines), 1, result.stderr)
        self.assertTrue(lines[0].startswith(f"plot_latent.py: {bad}: "), lines[0])
        self.assertFalse(os.path.exists(output))

    def test_bad_input(self):
        codes, vae = path("sigmoid_bernoulli_codes.h5"), path("sigmoid_bernoulli.h5")
        self.assert_error(path("absent.h5"), path("absent.h5"))
        self.assert_error(vae, vae)  # a VAE file where the codes belong
        self.assert_error("--maps", codes, "--vae", vae, "--maps", path("m.png"))
        self.assert_error(path("other.h5"), codes, "--vae", vae, "--heart", path("other.h5"),
                          "--maps", path("m.png"))


def main():
    global CARDIOBO
    if len(sys.argv) != 2 or not os.access(sys.argv[1], os.X_OK):
        print("usage: test_plot_latent.py CARDIOBO_EXECUTABLE")
        return 2
    CARDIOBO = sys.argv.pop(1)
    suite = unittest.defaultTestLoader.loadTestsFromModule(sys.modules[__name__])
    result = unittest.TextTestRunner(verbosity=2).run(suite)
    failed = len(result.failures) + len(result.errors)
    passed = result.testsRun - failed - len(result.skipped)
    print(f"{passed} passed, {failed} failed")
    return 1 if failed or result.testsRun == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
