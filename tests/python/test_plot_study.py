#!/usr/bin/python3
"""Tests of tools/plot_study.py on a tiny synthetic study folder written here (seed printed).

The folder follows docs/study.md and src/io/study_file.cpp: results.h5 (cardiobo.experiment) with
one heart of 200 nodes on a tilted ellipsoidal shell, 2 cases x 3 methods (bo-vae, fs, fh with a
hierarchy/ group), some string attributes stored as bytes and some as str, and in case 2 an
unfinished fs run (no theta, no metrics, finished = 0, nan in results.csv), and the matching
results.csv. Making a real one needs the built program and minutes of simulation.

Checked: the default run writes study_metrics.png and study_theta_<case>.png for the first two
cases (PNG signature, no NAME.tmp.png left) and prints each path, one a line; --cases and
--output-dir (a folder it creates); the bar statistics (mean and sample sd over the finished
cases, methods in order of first appearance) against NumPy; the principal-axes projection is the
same for a rotated and shifted copy of the heart (up to each axis' sign); bad input (missing
folder, missing results.csv, missing results.h5, wrong schema, a CSV without its columns, an
unknown case) exits 1 with exactly one stderr line "plot_study.py: error: FILE: ..." naming the
file and writes no PNG.

Run: /usr/bin/python3 tests/python/test_plot_study.py   (prints "N passed, N failed")
"""

import os
import shutil
import subprocess
import sys
import tempfile
import unittest

try:
    import h5py
    import numpy as np
except ImportError as error:
    print(f"test_plot_study: {error} (run with /usr/bin/python3, which has h5py)")
    sys.exit(1)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TOOLS = os.path.join(ROOT, "tools")
REPORT = os.path.join(TOOLS, "report.py")
PLOT_STUDY = os.path.join(TOOLS, "plot_study.py")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
SEED = 20261214
N_NODES = 200
HEART = "small"
CASES = [("small-lateral", [5, 6, 11]), ("gen-0", [2, 3])]
METHODS = [("bo-ei-post1", "bo-vae"), ("fs", "fs"), ("fh", "fh")]
HEADER = ("case,heart,segments,method,kind,evaluations,budget,dice,rmse,truth_infarct_fraction,"
          "estimate_infarct_fraction,vae_reconstruction_dice,best_value,seconds,stop_reason")

sys.path.insert(0, TOOLS)
import plot_study  # noqa: E402

_folder = None  # the temporary folder, made once in setUpModule
_rows = []      # the results.csv rows as written: (case, method, evaluations, dice, rmse)


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def heart_nodes(rng):
    """An ellipsoidal shell (semi-axes 40, 25, 20 mm, 8 mm thick), tilted and shifted."""
    direction = rng.normal(size=(N_NODES, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    radius = rng.uniform(0.8, 1.0, (N_NODES, 1))
    local = direction * radius * [40.0, 25.0, 20.0]
    return local @ random_rotation(rng).T + [-25.0, 35.0, 60.0]


def hierarchy(rng):
    # level 0: the root's two children, one splits; level 1: its two children, one splits; level 2.
    level = np.array([0, 0, 1, 1, 2, 2], np.int64)
    partition = np.array([397, 398, 390, 396, 380, 385], np.int64)
    nodes = np.array([120, 80, 70, 50, 45, 25], np.int64)
    split = np.array([1, 0, 1, 0, 0, 0], np.int64)
    theta = np.array([0.3, 0.15, 0.35, 0.16, 0.49, 0.15]) + rng.uniform(0.0, 0.01, 6)
    return {"level": level, "partition": partition, "nodes": nodes, "split": split, "theta": theta}


def make_study(folder, rng, schema="cardiobo.experiment"):
    nodes = heart_nodes(rng)
    segment = rng.integers(1, 19, N_NODES).astype(np.int64)
    rows = []
    lines = [HEADER]
    with h5py.File(os.path.join(folder, "results.h5"), "w") as f:
        meta = f.create_group("meta")
        meta.attrs["schema"] = np.bytes_(schema)  # fixed-length bytes, as some writers store it
        meta.attrs["schema_version"] = np.int64(1)
        f.attrs["study"] = "synthetic"
        f.create_dataset(f"hearts/{HEART}/nodes", data=nodes)
        f.create_dataset(f"hearts/{HEART}/segment", data=segment)
        for c, (case, segments) in enumerate(CASES):
            truth = np.where(np.isin(segment, segments), 0.5, 0.15)
            group = f.create_group(f"cases/{case}")
            group.attrs["heart"] = np.bytes_(HEART) if c == 0 else HEART
            group.attrs["segments"] = ",".join(map(str, segments))
            group.attrs["vae_reconstruction_dice"] = 0.8 + 0.05 * c
            group.create_dataset("truth_theta", data=truth)
            for m, (method, kind) in enumerate(METHODS):
                run = group.create_group(f"methods/{method}")
                run.attrs["method"] = np.bytes_(method) if m % 2 else method
                run.attrs["kind"] = kind
                unfinished = c == 1 and kind == "fs"
                evaluations = 0 if unfinished else int(rng.integers(20, 2000))
                run.attrs["evaluations"] = np.int64(evaluations)
                run.attrs["finished"] = np.int64(0 if unfinished else 1)
                run.attrs["stop_reason"] = "checkpoint" if unfinished else "budget"
                run.create_dataset("values", data=-rng.uniform(1.0, 10.0, evaluations))
                run.create_dataset("stage", data=np.zeros(evaluations, np.int64))
                if unfinished:
                    dice = rmse = float("nan")
                else:
                    dice, rmse = float(rng.uniform(0.3, 0.95)), float(rng.uniform(0.02, 0.2))
                    run.attrs["dice"], run.attrs["rmse"] = dice, rmse
                    estimate = np.clip(truth + rng.normal(0.0, 0.08, N_NODES), 0.15, 0.5)
                    run.create_dataset("theta", data=estimate)
                if kind == "fh":
                    for name, values in hierarchy(rng).items():
                        run.create_dataset(f"hierarchy/{name}", data=values)
                rows.append((case, method, evaluations, dice, rmse))
                lines.append(",".join([
                    case, HEART, " ".join(map(str, segments)), method, kind, str(evaluations),
                    "2000", f"{dice:.8g}", f"{rmse:.8g}", "0.2", "0.25", f"{0.8 + 0.05 * c:.8g}",
                    "-1.5", "3.25", "tree resolved" if kind == "fh" else "budget"]))
    with open(os.path.join(folder, "results.csv"), "w") as f:
        f.write("\n".join(lines) + "\n")
    return rows


def setUpModule():
    global _folder, _rows
    _folder = tempfile.TemporaryDirectory(prefix="cardiobo_plot_study_test_")
    rng = np.random.default_rng(SEED)
    print(f"seed {SEED}, files in {_folder.name}")
    os.mkdir(path("study"))
    _rows = make_study(path("study"), rng)
    os.mkdir(path("wrong_schema"))
    make_study(path("wrong_schema"), rng, schema="cardiobo.study-run")
    os.mkdir(path("no_csv"))
    make_study(path("no_csv"), rng)
    os.remove(path("no_csv", "results.csv"))
    os.mkdir(path("no_h5"))
    make_study(path("no_h5"), rng)
    os.remove(path("no_h5", "results.h5"))
    os.mkdir(path("bad_header"))
    make_study(path("bad_header"), rng)
    with open(path("bad_header", "results.csv"), "w") as f:
        f.write("case,heart,method\nsmall-lateral,small,fs\n")


def tearDownModule():
    _folder.cleanup()


def path(*names):
    return os.path.join(_folder.name, *names)


def run(*args):
    return subprocess.run([sys.executable, PLOT_STUDY, *args, "--dpi", "40"], capture_output=True,
                          text=True, timeout=120)


def pngs(folder):
    return sorted(name for name in os.listdir(folder) if name.endswith(".png"))


class PlotStudyTests(unittest.TestCase):
    def assert_pngs(self, result, folder, names):
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertEqual(result.stderr, "")
        expected = [os.path.join(folder, name) for name in names]
        self.assertEqual(result.stdout.splitlines(), expected)
        for output in expected:
            with open(output, "rb") as f:
                self.assertEqual(f.read(8), PNG_SIGNATURE, output)
            self.assertGreater(os.path.getsize(output), 1000, output)
        self.assertEqual(pngs(folder), sorted(names), "temporary or unexpected PNG left behind")

    def assert_error(self, bad_file, *args):
        folder = args[0] if args else None
        before = pngs(folder) if folder and os.path.isdir(folder) else []
        result = run(*args)
        self.assertEqual(result.returncode, 1, result.stderr)
        self.assertEqual(result.stdout, "")
        lines = result.stderr.splitlines()
        self.assertEqual(len(lines), 1, result.stderr)
        prefix = f"plot_study.py: error: {bad_file}: "
        self.assertTrue(lines[0].startswith(prefix), f"{lines[0]!r} does not start {prefix!r}")
        if folder and os.path.isdir(folder):
            self.assertEqual(pngs(folder), before, "a PNG was written")
        return lines[0]

    def test_default_figures(self):
        folder = path("study")
        for name in pngs(folder):
            os.remove(os.path.join(folder, name))
        result = run(folder)
        self.assert_pngs(result, folder, ["study_metrics.png", "study_theta_small-lateral.png",
                                          "study_theta_gen-0.png"])

    def test_study_report_is_one_page_with_the_tables_and_figures(self):
        folder = path("report_study")
        shutil.copytree(path("study"), folder)
        with open(os.path.join(folder, "summary.md"), "w") as f:
            f.write("# Study ci\n\n| method | Dice |\n|---|---|\n| fs | 0.41 ± 0.1 |\n\nPaired tests.\n")
        page = path("study.html")
        result = subprocess.run([sys.executable, REPORT, folder, "-o", page], capture_output=True, text=True,
                                timeout=300)
        self.assertEqual(result.returncode, 0, result.stderr)
        with open(page, encoding="utf-8") as f:
            html = f.read()
        self.assertIn("<th>method</th><th>Dice</th>", html)
        self.assertIn("<td>0.41 ± 0.1</td>", html)
        self.assertEqual(html.count('src="data:image/png;base64,'), 3)  # metrics + θ of two cases
        self.assertFalse(os.path.exists(page + ".tmp"))

    def test_chosen_case_and_output_dir(self):
        out = path("figures", "nested")
        shutil.rmtree(path("figures"), ignore_errors=True)
        result = run(path("study"), "--cases", "gen-0", "--output-dir", out)
        self.assert_pngs(result, out, ["study_metrics.png", "study_theta_gen-0.png"])

    def test_summary_statistics(self):
        rows = plot_study.read_csv(path("study", "results.csv"))
        _, finished, _ = plot_study.read_results(path("study", "results.h5"), [], [])
        summary = plot_study.method_summary(rows, finished)
        self.assertEqual(list(summary), [m for m, _ in METHODS])
        self.assertEqual([summary[m]["kind"] for m in summary], [k for _, k in METHODS])
        for method, _ in METHODS:
            kept = [r for r in _rows if r[1] == method and np.isfinite(r[3])]
            for column, metric in ((2, "evaluations"), (3, "dice"), (4, "rmse")):
                values = np.array([r[column] for r in kept], float)
                mean, sd, n = summary[method]["stats"][metric]
                self.assertEqual(n, len(values), (method, metric))
                self.assertAlmostEqual(mean, values.mean(), places=6)
                if len(values) > 1:
                    self.assertAlmostEqual(sd, values.std(ddof=1), places=6)
                else:
                    self.assertTrue(np.isnan(sd))
        self.assertEqual(summary["fs"]["stats"]["dice"][2], 1)  # the unfinished run is left out
        # A run results.h5 marks unfinished is left out even when its CSV row has numbers.
        summary = plot_study.method_summary(rows, {("small-lateral", "fh"): False})
        self.assertEqual(summary["fh"]["stats"]["dice"][2], 1)

    def test_projection_independent_of_orientation(self):
        rng = np.random.default_rng(SEED + 1)
        nodes = heart_nodes(rng)
        moved = nodes @ random_rotation(rng).T + [100.0, -3.0, 7.0]
        for a, b in zip(plot_study.principal_projection(nodes), plot_study.principal_projection(moved)):
            self.assertTrue(np.allclose(np.abs(a), np.abs(b), atol=1e-8))
        u, v, w = plot_study.principal_projection(nodes)
        self.assertGreater(np.var(u), np.var(v))
        self.assertGreater(np.var(v), np.var(w))

    def test_missing_folder(self):
        self.assert_error(path("absent"), path("absent"))

    def test_missing_csv(self):
        line = self.assert_error(path("no_csv", "results.csv"), path("no_csv"))
        self.assertIn("no such file", line)

    def test_missing_h5(self):
        self.assert_error(path("no_h5", "results.h5"), path("no_h5"))

    def test_wrong_schema(self):
        line = self.assert_error(path("wrong_schema", "results.h5"), path("wrong_schema"))
        self.assertIn("cardiobo.study-run", line)
        self.assertIn("cardiobo.experiment", line)

    def test_wrong_csv_header(self):
        line = self.assert_error(path("bad_header", "results.csv"), path("bad_header"))
        self.assertIn("dice", line)

    def test_unknown_case(self):
        line = self.assert_error(path("study", "results.csv"), path("study"), "--cases", "nope")
        self.assertIn("nope", line)


def main():
    suite = unittest.defaultTestLoader.loadTestsFromModule(sys.modules[__name__])
    result = unittest.TextTestRunner(verbosity=2).run(suite)
    failed = len(result.failures) + len(result.errors)
    passed = result.testsRun - failed - len(result.skipped)
    print(f"{passed} passed, {failed} failed")
    return 1 if failed or result.testsRun == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
