#!/usr/bin/python3
"""Tests of tools/plot_bo.py on tiny synthetic files written here with h5py (seed printed).

An estimate file (cardiobo.estimate: /trace of 12 evaluations in d = 2, 5 of them the initial
design, hyperparameters NaN for iteration 0) and a VAE file holding only /meta and /priors
follow docs/file-formats.md. Checked: the convergence and search figures are PNGs and no
NAME.tmp.png is left; the NumPy GP mean interpolates the data it was conditioned on (noise
variance 1e-6 of the standardised values: the mean at a data point is within 1e-3 relative of
its value, the bound of a near-noise-free GP); bad input (not HDF5, wrong schema, --search
without --vae, --search for d = 3) exits 1 with one stderr line naming the file and writes nothing.

Study-run files (cardiobo.study-run, DIR/runs/<case>/<method>.h5 of `cardiobo experiment`, as in
docs/file-formats.md "Study files") of every kind: bo-vae (stage 0 the initial design), fs (stage
0) and fh (stage the level), one with NaN values (failed simulations), one with bytes attributes
and no /stage, one of another case, one with no evaluation. Checked: each draws a convergence PNG,
alone and overlaid with the others and with an estimate file; the running best is the maximum so
far ignoring NaN; overlay labels are the method names (with the case where the runs span two
cases, with the path where a label repeats); --vae or --search with a study-run file, --search
with several files, a run with no evaluation and a results.h5 each exit 1 with one stderr line
naming the file and write nothing.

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


def make_study_run(path, rng, method, kind, case="small-g1", n=14, nan_at=(), stage=True,
                   as_bytes=False):
    """A study-run file: n evaluations of p parameters each, the best's theta on 50 nodes."""
    p = {"bo-vae": 2, "fs": 3, "fh": 2}[kind]
    values = -rng.uniform(20.0, 2000.0, n)
    values[list(nan_at)] = np.nan
    stages = {"bo-vae": np.concatenate([np.zeros(min(5, n)), np.arange(1, n - 4)])[:n],
              "fs": np.zeros(n), "fh": np.repeat(np.arange(3), -(-n // 3))[:n]}[kind]
    string = np.bytes_ if as_bytes else str
    with h5py.File(path, "w") as f:
        write_meta(f, "cardiobo.study-run")
        for name, value in (("case", case), ("heart", "small"), ("method", method), ("kind", kind),
                            ("segments", "4,9,10"), ("options", f"kind={kind} budget={n}"),
                            ("stop_reason", "budget")):
            f.attrs[name] = string(value)
        f.attrs["finished"] = np.int64(1)
        f.attrs["budget"] = np.int64(n)
        f.attrs["evaluations"] = np.int64(n)
        f.attrs["seconds"] = 1.5
        f.create_dataset("values", data=values)
        if stage:
            f.create_dataset("stage", data=stages.astype(np.int64))
        f.create_dataset("parameters", data=rng.uniform(-1.0, 1.0, n * p))
        f.create_dataset("parameter_count", data=np.full(n, p, np.int64))
        f.create_dataset("truth_theta", data=np.full(50, 0.15))
        if n:
            f.attrs["dice"], f.attrs["rmse"] = 0.6, 0.1
            f.create_dataset("theta", data=rng.uniform(0.15, 0.5, 50))
        if kind == "fh":
            for name, data in (("level", [0, 0, 1]), ("partition", [7, 8, 5]),
                               ("nodes", [30, 20, 15]), ("split", [1, 0, 0])):
                f.create_dataset(f"hierarchy/{name}", data=np.array(data, np.int64))
            f.create_dataset("hierarchy/theta", data=np.array([0.3, 0.15, 0.45]))
    return values


def make_experiment(path):
    with h5py.File(path, "w") as f:
        write_meta(f, "cardiobo.experiment")
        f.create_dataset("hearts/small/nodes", data=np.zeros((50, 3)))


def run(*args):
    return subprocess.run([sys.executable, PLOT_BO, *args], capture_output=True, text=True)


class Files(unittest.TestCase):
    """The synthetic files, made once per test class in a temporary folder."""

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
        cls.runs = {}  # name -> (path, values)
        for name, method, kind, extra in (
                ("bo", "bo-ei-post1", "bo-vae", {}), ("fs", "fs", "fs", {"nan_at": (0, 4)}),
                ("fh", "fh", "fh", {"as_bytes": True}), ("nostage", "bo-ei", "bo-vae", {"stage": False}),
                ("other_case", "fs", "fs", {"case": "small-lateral"}), ("empty", "fs", "fs", {"n": 0})):
            run_path = os.path.join(cls.folder.name, f"run_{name}.h5")
            cls.runs[name] = (run_path, make_study_run(run_path, rng, method, kind, **extra))
        cls.experiment = os.path.join(cls.folder.name, "results.h5")
        make_experiment(cls.experiment)

    @classmethod
    def tearDownClass(cls):
        cls.folder.cleanup()

    def png(self, path):
        with open(path, "rb") as f:
            self.assertEqual(f.read(8), PNG_SIGNATURE)
        self.assertFalse(os.path.exists(path[:-4] + ".tmp.png"))


class PlotBo(Files):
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


class PlotBoStudyRuns(Files):
    def path(self, name):
        return self.runs[name][0]

    def assert_one_line_error(self, args, bad_file, fragment, output):
        result = run(*args)
        self.assertEqual(result.returncode, 1, args)
        lines = result.stderr.strip().splitlines()
        self.assertEqual(len(lines), 1, result.stderr)
        self.assertTrue(lines[0].startswith(f"plot_bo.py: {bad_file}: "), lines[0])
        self.assertIn(fragment, lines[0])
        self.assertFalse(os.path.exists(output))
        self.assertFalse(os.path.exists(output[:-4] + ".tmp.png"))

    def test_each_method_draws_its_convergence(self):
        for name in ("bo", "fs", "fh", "nostage"):
            with self.subTest(run=name):
                out = os.path.join(self.folder.name, f"conv_{name}.png")
                result = run(self.path(name), "-o", out, "--dpi", "40")
                self.assertEqual(result.returncode, 0, result.stderr)
                self.assertEqual(result.stderr, "")
                self.png(out)

    def test_overlay_of_runs_and_an_estimate(self):
        for files in ((self.path("bo"), self.path("fs"), self.path("fh")),
                      (self.path("bo"), self.path("fs"), self.path("other_case"), self.est)):
            with self.subTest(files=len(files)):
                out = os.path.join(self.folder.name, f"overlay_{len(files)}.png")
                result = run(*files, "-o", out, "--dpi", "40")
                self.assertEqual(result.returncode, 0, result.stderr)
                self.png(out)

    def test_running_best_ignores_nan(self):
        path, values = self.runs["fs"]
        trace = plot_bo.read_trace(path)
        self.assertEqual(trace["schema"], "cardiobo.study-run")
        self.assertEqual((trace["method"], trace["kind"], trace["case"]), ("fs", "fs", "small-g1"))
        np.testing.assert_array_equal(trace["values"], values)
        expected = [np.nanmax(values[:k + 1]) if np.isfinite(values[:k + 1]).any() else np.nan
                    for k in range(len(values))]
        np.testing.assert_array_equal(trace["best"], expected)
        self.assertTrue(np.isnan(trace["best"][0]))  # the first evaluation failed
        self.assertEqual(plot_bo.read_trace(self.path("fh"))["method"], "fh")  # bytes attributes
        self.assertTrue(np.all(plot_bo.read_trace(self.path("nostage"))["stage"] == 0))
        # An estimate file reads as before: its own /trace/best_value.
        estimate = plot_bo.read_trace(self.est)
        self.assertEqual(estimate["schema"], "cardiobo.estimate")
        np.testing.assert_array_equal(estimate["best"], np.maximum.accumulate(self.data[1]))

    def test_overlay_labels_are_method_names(self):
        names = ("bo", "fs", "fh")
        paths = [self.path(n) for n in names]
        traces = [plot_bo.read_trace(p) for p in paths]
        self.assertEqual(plot_bo.overlay_labels(traces, paths), ["bo-ei-post1", "fs", "fh"])
        self.assertEqual(plot_bo.overlay_title(traces), "case small-g1: 3 runs")
        paths = [self.path("fs"), self.path("other_case"), self.est]
        traces = [plot_bo.read_trace(p) for p in paths]
        self.assertEqual(plot_bo.overlay_labels(traces, paths),
                         ["fs, small-g1", "fs, small-lateral", "est.h5: ei-post1"])
        paths = [self.path("fs"), self.path("fs")]
        traces = [plot_bo.read_trace(p) for p in paths]
        self.assertEqual(plot_bo.overlay_labels(traces, paths), [f"fs ({p})" for p in paths])

    def test_latent_views_refused_for_study_runs(self):
        out = os.path.join(self.folder.name, "refused.png")
        search = os.path.join(self.folder.name, "refused_search.png")
        for name in ("bo", "fs", "fh"):
            for extra in (("--vae", self.vae, "--search", search), ("--search", search),
                          ("--vae", self.vae)):
                with self.subTest(run=name, options=extra):
                    self.assert_one_line_error((self.path(name), "-o", out, *extra), self.path(name),
                                               "only for BO-VAE estimate files", out)
                    self.assertFalse(os.path.exists(search))
        # Also when the study run comes after an estimate file.
        self.assert_one_line_error((self.est, self.path("fs"), "-o", out, "--vae", self.vae),
                                   self.path("fs"), "only for BO-VAE estimate files", out)

    def test_search_reads_one_estimate(self):
        out = os.path.join(self.folder.name, "two.png")
        search = os.path.join(self.folder.name, "two_search.png")
        self.assert_one_line_error((self.est, self.est, "-o", out, "--vae", self.vae, "--search",
                                    search), "--search", "one estimate file", out)
        self.assertFalse(os.path.exists(search))

    def test_bad_study_input(self):
        out = os.path.join(self.folder.name, "bad_run.png")
        self.assert_one_line_error((self.path("empty"), "-o", out), self.path("empty"),
                                   "no evaluations", out)
        self.assert_one_line_error((self.path("bo"), self.path("empty"), "-o", out),
                                   self.path("empty"), "no evaluations", out)
        self.assert_one_line_error((self.experiment, "-o", out), self.experiment,
                                   "cardiobo.study-run", out)
        absent = os.path.join(self.folder.name, "absent.h5")
        self.assert_one_line_error((self.path("fs"), absent, "-o", out), absent, "no such file", out)


if __name__ == "__main__":
    unittest.main(verbosity=2)
