#!/usr/bin/python3
"""Tests of tools/plot_bo.py on tiny synthetic files written here with h5py (seed printed).

An estimate file (cardiobo.estimate: /trace of 12 evaluations in d = 2, 5 of them the initial
design, hyperparameters NaN for iteration 0) and a VAE file holding only /meta and /priors
follow docs/file-formats.md. Checked: the convergence and search figures are PNGs and no
NAME.tmp.png is left; the NumPy GP mean interpolates the data it was conditioned on (noise
variance 1e-6 of the standardised values: the mean at a data point is within 1e-3 relative of
its value, the bound of a near-noise-free GP); bad input (not HDF5, wrong schema, --search
without --vae, --search for d = 3) exits 1 with one stderr line naming the file and writes nothing.

Run: /usr/bin/python3 tests/python/test_plot_bo.py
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
    print(f"test_plot_bo: {error} (run with /usr/bin/python3, which has h5py)")
    sys.exit(1)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TOOLS = os.path.join(ROOT, "tools")
PLOT_BO = os.path.join(TOOLS, "plot_bo.py")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
SEED = 20261213

sys.path.insert(0, TOOLS)
import plot_bo  # noqa: E402


def write_meta(f, schema):
    meta = f.create_group("meta")
    meta.attrs["schema"] = schema
    meta.attrs["schema_version"] = np.int64(1)
    meta.attrs["seed"] = np.int64(SEED)


def make_estimate(path, rng, d=2, n=12):
    points = rng.uniform(-4.0, 4.0, (n, d))
    values = -np.sum((points - 0.7) ** 2, axis=1) - 0.1
    iteration = np.concatenate([np.zeros(5), np.arange(1, n - 4)]).astype(np.int64)
    hyper = np.full((n - 4, d + 2), np.nan)
    hyper[1:] = [0.0] + [np.log(2.0)] * d + [np.log(1e-6)]
    with h5py.File(path, "w") as f:
        write_meta(f, "cardiobo.estimate")
        f.create_dataset("trace/points", data=points)
        f.create_dataset("trace/values", data=values)
        f.create_dataset("trace/best_value", data=np.maximum.accumulate(values))
        f.create_dataset("trace/iteration", data=iteration)
        f.create_dataset("trace/hyperparameters", data=hyper)
        f.create_group("options").attrs["acquisition"] = "ei-post1"
        f.create_group("metrics").attrs["dice"] = 0.8
    return points, values, hyper[-1]


def make_vae(path):
    with h5py.File(path, "w") as f:
        write_meta(f, "cardiobo.vae")
        for name, k in (("isotropic", 1), ("post1", 1), ("postk", 2)):
            g = f.create_group(f"priors/{name}")
            g.create_dataset("weights", data=np.full(k, 1.0 / k))
            g.create_dataset("means", data=np.linspace(-1.0, 1.0, 2 * k).reshape(k, 2))
            g.create_dataset("covariances", data=np.array([[[1.0, 0.3], [0.3, 0.5]]] * k))


def run(*args):
    return subprocess.run([sys.executable, PLOT_BO, *args], capture_output=True, text=True)


class PlotBo(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        print(f"seed {SEED}")
        cls.folder = tempfile.TemporaryDirectory()
        rng = np.random.default_rng(SEED)
        cls.est = os.path.join(cls.folder.name, "est.h5")
        cls.est3 = os.path.join(cls.folder.name, "est3.h5")
        cls.vae = os.path.join(cls.folder.name, "vae.h5")
        cls.data = make_estimate(cls.est, rng)
        make_estimate(cls.est3, rng, d=3)
        make_vae(cls.vae)

    @classmethod
    def tearDownClass(cls):
        cls.folder.cleanup()

    def png(self, path):
        with open(path, "rb") as f:
            self.assertEqual(f.read(8), PNG_SIGNATURE)
        self.assertFalse(os.path.exists(path[:-4] + ".tmp.png"))

    def test_writes_convergence_and_search_figures(self):
        conv = os.path.join(self.folder.name, "conv.png")
        search = os.path.join(self.folder.name, "search.png")
        result = run(self.est, "-o", conv, "--vae", self.vae, "--search", search)
        self.assertEqual(result.returncode, 0, result.stderr)
        self.png(conv)
        self.png(search)

    def test_gp_mean_interpolates_its_data(self):
        points, values, hyper = self.data
        mean = plot_bo.gp_mean(points, values, hyper, points)
        np.testing.assert_allclose(mean, values, rtol=1e-3, atol=1e-3 * np.abs(values).max())

    def test_bad_input_is_one_line_and_writes_nothing(self):
        out = os.path.join(self.folder.name, "bad.png")
        text_file = os.path.join(self.folder.name, "not.h5")
        with open(text_file, "w") as f:
            f.write("no\n")
        for args, fragment in (((text_file, "-o", out), text_file),
                               ((self.vae, "-o", out), "schema"),
                               ((self.est, "-o", out, "--search", out), "--search"),
                               ((self.est3, "-o", out, "--vae", self.vae, "--search", out), "d = 3")):
            result = run(*args)
            self.assertEqual(result.returncode, 1, args)
            lines = result.stderr.strip().splitlines()
            self.assertEqual(len(lines), 1, result.stderr)
            self.assertIn(fragment, lines[0])
            self.assertFalse(os.path.exists(out))


if __name__ == "__main__":
    unittest.main(verbosity=2)
