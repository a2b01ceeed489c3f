#!/usr/bin/python3
"""Tests of tools/plot_ecg.py and tools/plot_field.py on tiny synthetic HDF5 files.

The files are made here with h5py in a temporary folder: a heart file (cardiobo.heart) and a
simulation file (cardiobo.simulation) with a few dozen nodes, 3 electrodes named A01 A02 P01,
12-lead data and two fields, filled from a fixed, printed seed. Making real ones needs the built
program and ~40 s, so the layout here follows docs/file-formats.md and `cardiobo simulate`.

A study's results.h5 (cardiobo.experiment, docs/file-formats.md "Study files") has one heart of
N_NODES nodes, two cases and per case a bo-vae, an fs and an fh run (the fh with hierarchy/), in
the second case an unfinished fs run without theta, and a run file (cardiobo.study-run).

Checked: each tool writes a PNG (non-empty, PNG signature, no NAME.tmp.png left), and each bad
input (missing file, not HDF5, wrong /meta schema, missing dataset, field index out of range)
exits 1 with exactly one stderr line "TOOL: FILE: ..." naming the file and writes nothing.
plot_field.py draws results.h5's θ of every method with --case --method (and --method truth, and
the segments) as it draws a simulation's θ, the values the ones of the method's group; a missing
case or method, a method without theta, --case without --method and the reverse, --case for a
simulation file, a quantity results.h5 lacks and a run file exit 1 in the same way.

Run: /usr/bin/python3 tests/python/test_plot_tools.py   (prints "N passed, N failed")
"""

import argparse
import os
import subprocess
import sys
import tempfile
import unittest

try:
    import h5py
    import numpy as np
except ImportError as error:
    print(f"test_plot_tools: {error} (run with /usr/bin/python3, which has h5py)")
    sys.exit(1)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PLOT_ECG = os.path.join(ROOT, "tools", "plot_ecg.py")
PLOT_FIELD = os.path.join(ROOT, "tools", "plot_field.py")
sys.path.insert(0, os.path.join(ROOT, "tools"))
import plot_field  # noqa: E402
import plot_ecg  # noqa: E402
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
SEED = 20261212
LEADS12 = ["I", "II", "III", "aVR", "aVL", "aVF", "V1", "V2", "V3", "V4", "V5", "V6"]
ELECTRODES = ["A01", "A02", "P01"]
N_NODES, T_SAMPLES = 40, 60

_folder = None  # the temporary folder with the synthetic files, made once in setUpModule


def write_meta(f, schema):
    meta = f.create_group("meta")
    meta.attrs["schema"] = schema
    meta.attrs["schema_version"] = np.int64(1)
    meta.attrs["cardiobo_version"] = "0.1.0"
    meta.attrs["created_utc"] = "2026-12-12T00:00:00Z"
    meta.attrs["config"] = "seed: 1\n"
    meta.attrs["seed"] = np.int64(SEED)


def strings(group, name, values):
    group.create_dataset(name, data=np.array(values, dtype=object),
                         dtype=h5py.string_dtype("utf-8"))


def make_heart(path, rng, with_depth=True):
    nodes = rng.normal(0.0, 20.0, (N_NODES, 3)) + [-25.0, 35.0, 60.0]
    # Every label 1..18 at least once, the rest random, so label indexing errors show.
    segment = np.concatenate([np.arange(1, 19), rng.integers(1, 19, N_NODES - 18)]).astype(np.uint8)
    with h5py.File(path, "w") as f:
        write_meta(f, "cardiobo.heart")
        f["meta"].attrs["name"] = "synthetic"
        heart = f.create_group("heart")
        heart["nodes"] = nodes
        heart["segment"] = segment
        if with_depth:
            heart["depth"] = rng.uniform(0.0, 1.0, N_NODES)
        fibres = rng.normal(size=(N_NODES, 3))
        heart["fibres"] = fibres / np.linalg.norm(fibres, axis=1, keepdims=True)
        heart.attrs["frame_axes"] = np.eye(3).ravel(order="F")
        heart.attrs["frame_origin_mm"] = np.array([-25.0, 35.0, 60.0])
        torso = f.create_group("torso")
        torso["vertices"] = rng.normal(0.0, 100.0, (4, 3))
        torso["triangles"] = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]], np.int32)
        electrodes = f.create_group("electrodes")
        electrodes["positions"] = np.array([[50.0, 100.0, 40.0], [-50.0, 100.0, 40.0],
                                            [0.0, -90.0, 40.0]])
        strings(electrodes, "names", ELECTRODES)
        leads = f.create_group("leads12")
        leads["matrix"] = rng.normal(size=(12, len(ELECTRODES)))
        strings(leads, "names", LEADS12)


def make_simulation(path, rng, schema="cardiobo.simulation", fields=2, drop=None):
    """A simulation file; drop names one dataset path to leave out."""
    times = np.arange(T_SAMPLES, dtype=float) * 5.0
    with h5py.File(path, "w") as f:
        write_meta(f, schema)
        f["meta"].attrs["heart"] = "synthetic"
        ecg = f.create_group("ecg")
        ecg.attrs["units"] = "mV, average-referenced over the electrodes"
        ecg["times_ms"] = times
        strings(ecg, "electrode_names", ELECTRODES)
        strings(ecg, "leads12_names", LEADS12)
        heart = f.create_group("heart")
        heart["nodes"] = rng.normal(0.0, 20.0, (N_NODES, 3))
        heart["segment"] = rng.integers(1, 19, N_NODES).astype(np.uint8)
        group = f.create_group("fields")
        group.attrs["count"] = fields
        for b in range(fields):
            activation = rng.uniform(0.0, 120.0, N_NODES)
            activation[rng.choice(N_NODES, 5, replace=False)] = np.nan
            data = {
                "theta": np.where(rng.uniform(size=N_NODES) < 0.3, 0.5, 0.15),
                "activation_ms": activation,
                "repolarisation_ms": activation + 250.0,
                "ecg": rng.normal(0.0, 0.5, (T_SAMPLES, len(ELECTRODES))).astype(np.float32),
                "ecg12": rng.normal(0.0, 0.5, (T_SAMPLES, 12)),
            }
            for name, values in data.items():
                if drop != f"/fields/{b}/{name}":
                    group.create_dataset(f"{b}/{name}", data=values)


def make_measurement(path, rng, with_ecg12=True):
    """A measurement file (cardiobo.ecg) of all electrodes but the first, as an import
    with missing leads writes it."""
    kept = ELECTRODES[1:]
    with h5py.File(path, "w") as f:
        write_meta(f, "cardiobo.ecg")
        f["times_ms"] = np.arange(T_SAMPLES, dtype=float) * 5.0
        f["ecg"] = rng.normal(0.0, 0.5, (T_SAMPLES, len(kept)))
        f["ecg"].attrs["units"] = "mV, samples x electrodes, average-referenced"
        strings(f, "electrode_names", kept)
        if with_ecg12:
            f["ecg12"] = rng.normal(0.0, 0.5, (T_SAMPLES, 12))
            strings(f, "leads12_names", LEADS12)


STUDY_CASES = {"small-g1": [4, 9, 10], "small-lateral": [5, 6, 11]}
STUDY_METHODS = [("bo-ei-post1", "bo-vae"), ("fs", "fs"), ("fh", "fh")]
_study_theta = {}  # (case, method or "truth") -> the θ written to results.h5


def write_run(group, rng, method, kind, case, truth, unfinished=False):
    """The attributes and datasets of one run (case x method), as in a run file or results.h5."""
    n = 0 if unfinished else 12
    for name, value in (("case", case), ("heart", "small"), ("method", method), ("kind", kind),
                        ("segments", ",".join(map(str, STUDY_CASES[case]))),
                        ("options", f"kind={kind}"), ("stop_reason", "checkpoint" if unfinished else "budget")):
        group.attrs[name] = value
    group.attrs["finished"] = np.int64(0 if unfinished else 1)
    group.attrs["budget"] = np.int64(12)
    group.attrs["evaluations"] = np.int64(n)
    group.attrs["seconds"] = 0.5
    group.create_dataset("values", data=-rng.uniform(1.0, 100.0, n))
    group.create_dataset("stage", data=np.zeros(n, np.int64))
    group.create_dataset("parameters", data=rng.uniform(-1.0, 1.0, 2 * n))
    group.create_dataset("parameter_count", data=np.full(n, 2, np.int64))
    group.create_dataset("truth_theta", data=truth)
    if unfinished:
        return None
    group.attrs["dice"], group.attrs["rmse"] = float(rng.uniform(0.3, 0.9)), 0.1
    theta = np.clip(truth + rng.normal(0.0, 0.05, len(truth)), 0.15, 0.5)
    group.create_dataset("theta", data=theta)
    if kind == "bo-vae":
        group.create_dataset("uncertainty/infarct_probability", data=rng.uniform(0.0, 1.0, len(truth)))
    if kind == "fh":
        for name, data in (("level", [0, 0]), ("partition", [3, 4]), ("nodes", [25, 15]),
                           ("split", [0, 0])):
            group.create_dataset(f"hierarchy/{name}", data=np.array(data, np.int64))
        group.create_dataset("hierarchy/theta", data=np.array([0.15, 0.5]))
    return theta


def make_experiment(path, rng):
    """results.h5 of a study; the θ written go to _study_theta."""
    nodes = rng.normal(0.0, 20.0, (N_NODES, 3)) + [-25.0, 35.0, 60.0]
    segment = np.concatenate([np.arange(1, 19), rng.integers(1, 19, N_NODES - 18)]).astype(np.int64)
    with h5py.File(path, "w") as f:
        write_meta(f, "cardiobo.experiment")
        f.attrs["study"] = "synthetic"
        f.create_dataset("hearts/small/nodes", data=nodes)
        f.create_dataset("hearts/small/segment", data=segment)
        for c, (case, segments) in enumerate(STUDY_CASES.items()):
            truth = np.where(np.isin(segment, segments), 0.5, 0.15)
            group = f.create_group(f"cases/{case}")
            group.attrs["heart"] = np.bytes_("small") if c else "small"
            group.attrs["segments"] = ",".join(map(str, segments))
            group.create_dataset("truth_theta", data=truth)
            _study_theta[(case, "truth")] = truth
            for method, kind in STUDY_METHODS:
                _study_theta[(case, method)] = write_run(
                    group.create_group(f"methods/{method}"), rng, method, kind, case, truth,
                    unfinished=(c == 1 and kind == "fs"))


def make_study_run(path, rng):
    with h5py.File(path, "w") as f:
        write_meta(f, "cardiobo.study-run")
        write_run(f, rng, "fs", "fs", "small-g1", np.full(N_NODES, 0.15))


def setUpModule():
    global _folder
    _folder = tempfile.TemporaryDirectory(prefix="cardiobo_plot_test_")
    rng = np.random.default_rng(SEED)
    print(f"seed {SEED}, files in {_folder.name}")
    make_heart(path("heart.h5"), rng)
    make_heart(path("heart_no_depth.h5"), rng, with_depth=False)
    make_simulation(path("sim.h5"), rng)
    make_measurement(path("measured.h5"), rng)
    make_measurement(path("measured_no_ecg12.h5"), rng, with_ecg12=False)
    make_simulation(path("no_ecg12.h5"), rng, drop="/fields/0/ecg12")
    make_simulation(path("no_activation.h5"), rng, drop="/fields/0/activation_ms")
    make_simulation(path("theta_schema.h5"), rng, schema="cardiobo.theta")
    make_experiment(path("results.h5"), rng)
    make_study_run(path("run_fs.h5"), rng)
    with open(path("not_hdf5.h5"), "w") as f:
        f.write("this is text, not HDF5\n")


def tearDownModule():
    _folder.cleanup()


def path(name):
    return os.path.join(_folder.name, name)


def run(tool, *args):
    return subprocess.run([sys.executable, tool, *args, "--dpi", "40"], capture_output=True,
                          text=True, timeout=120)


class ToolCase(unittest.TestCase):
    def assert_png(self, tool, output, *args):
        result = run(tool, *args, "-o", output)
        self.assertEqual(result.returncode, 0, result.stderr)
        with open(output, "rb") as f:
            head = f.read(8)
        self.assertEqual(head, PNG_SIGNATURE)
        self.assertGreater(os.path.getsize(output), 1000)
        stem = output[:-4]
        self.assertFalse(os.path.exists(stem + ".tmp.png"), "temporary PNG left behind")

    def assert_error(self, tool, bad_file, *args):
        output = path("should_not_exist.png")
        result = run(tool, *args, "-o", output)
        self.assertEqual(result.returncode, 1, result.stderr)
        lines = result.stderr.splitlines()
        self.assertEqual(len(lines), 1, result.stderr)
        prefix = f"{os.path.basename(tool)}: {bad_file}: "
        self.assertTrue(lines[0].startswith(prefix), f"{lines[0]!r} does not start {prefix!r}")
        self.assertFalse(os.path.exists(output))
        self.assertFalse(os.path.exists(path("should_not_exist.tmp.png")))
        return lines[0]


class PlotEcgTests(ToolCase):
    def test_12_leads(self):
        self.assert_png(PLOT_ECG, path("ecg12.png"), path("sim.h5"))

    def test_12_leads_two_fields_of_one_file(self):
        self.assert_png(PLOT_ECG, path("ecg12_compare.png"), path("sim.h5"), "--field", "1",
                        "--compare-field", "0")

    def test_120_leads_compared_with_another_file(self):
        self.assert_png(PLOT_ECG, path("ecg120.png"), path("sim.h5"), "--leads", "120",
                        "--compare", path("sim.h5"), "--compare-field", "1")

    def test_120_leads_grid_from_heart(self):
        self.assert_png(PLOT_ECG, path("ecg120_heart.png"), path("sim.h5"), "--leads", "120",
                        "--heart", path("heart.h5"))

    def test_measured(self):
        self.assert_png(PLOT_ECG, path("ecg_measured.png"), path("sim.h5"),
                        "--measured", path("measured.h5"))
        self.assert_png(PLOT_ECG, path("ecg120_measured.png"), path("sim.h5"), "--leads", "120",
                        "--measured", path("measured_no_ecg12.h5"))
        trace = plot_ecg.Trace(path("measured.h5"), 0, 120, "measured", None)
        with h5py.File(path("measured.h5"), "r") as f:
            np.testing.assert_array_equal(trace.values, f["ecg"][()])
        self.assertIsNone(trace.get(ELECTRODES[0]))  # not recorded: drawn for the first file alone

    def test_measured_without_twelve_leads(self):
        line = self.assert_error(PLOT_ECG, path("measured_no_ecg12.h5"), path("sim.h5"),
                                 "--measured", path("measured_no_ecg12.h5"))
        self.assertIn("no /ecg12", line)

    def test_missing_file(self):
        self.assert_error(PLOT_ECG, path("absent.h5"), path("absent.h5"))

    def test_missing_compare_file(self):
        self.assert_error(PLOT_ECG, path("absent.h5"), path("sim.h5"),
                          "--compare", path("absent.h5"))

    def test_not_hdf5(self):
        line = self.assert_error(PLOT_ECG, path("not_hdf5.h5"), path("not_hdf5.h5"))
        self.assertIn("not an HDF5 file", line)

    def test_wrong_schema(self):
        line = self.assert_error(PLOT_ECG, path("heart.h5"), path("heart.h5"))
        self.assertIn("cardiobo.heart", line)
        self.assert_error(PLOT_ECG, path("theta_schema.h5"), path("theta_schema.h5"))

    def test_missing_dataset(self):
        line = self.assert_error(PLOT_ECG, path("no_ecg12.h5"), path("no_ecg12.h5"))
        self.assertIn("/fields/0/ecg12", line)

    def test_field_out_of_range(self):
        line = self.assert_error(PLOT_ECG, path("sim.h5"), path("sim.h5"), "--field", "2")
        self.assertIn("out of range", line)
        self.assert_error(PLOT_ECG, path("sim.h5"), path("sim.h5"), "--compare-field", "-1")


class PlotFieldTests(ToolCase):
    def test_simulation_quantities(self):
        for quantity in ("activation", "repolarisation", "theta", "segment"):
            with self.subTest(quantity=quantity):
                self.assert_png(PLOT_FIELD, path(f"map_{quantity}.png"), path("sim.h5"),
                                "--quantity", quantity, "--field", "1")

    def test_heart_quantities_all_views(self):
        for quantity in ("segment", "depth"):
            with self.subTest(quantity=quantity):
                self.assert_png(PLOT_FIELD, path(f"heart_{quantity}.png"), path("heart.h5"),
                                "--quantity", quantity,
                                "--views", "anterior,posterior,left,right,base,apex")

    def test_missing_file(self):
        self.assert_error(PLOT_FIELD, path("absent.h5"), path("absent.h5"),
                          "--quantity", "segment")

    def test_not_hdf5(self):
        self.assert_error(PLOT_FIELD, path("not_hdf5.h5"), path("not_hdf5.h5"),
                          "--quantity", "segment")

    def test_wrong_schema(self):
        self.assert_error(PLOT_FIELD, path("theta_schema.h5"), path("theta_schema.h5"),
                          "--quantity", "segment")
        # Activation times live in simulation files only.
        self.assert_error(PLOT_FIELD, path("heart.h5"), path("heart.h5"),
                          "--quantity", "activation")

    def test_missing_dataset(self):
        line = self.assert_error(PLOT_FIELD, path("no_activation.h5"), path("no_activation.h5"),
                                 "--quantity", "activation")
        self.assertIn("/fields/0/activation_ms", line)
        self.assert_error(PLOT_FIELD, path("heart_no_depth.h5"), path("heart_no_depth.h5"),
                          "--quantity", "depth")

    def test_field_out_of_range(self):
        line = self.assert_error(PLOT_FIELD, path("sim.h5"), path("sim.h5"),
                                 "--quantity", "theta", "--field", "7")
        self.assertIn("out of range", line)


class PlotFieldUncertaintyTests(ToolCase):
    def test_a_bo_vae_runs_probability(self):
        self.assert_png(PLOT_FIELD, path("study_p.png"), path("results.h5"), "--quantity",
                        "infarct_probability", "--case", "small-g1", "--method", "bo-ei-post1")
        args = argparse.Namespace(input=path("results.h5"), quantity="infarct_probability", field=0,
                                  case="small-g1", method="bo-ei-post1")
        data = plot_field.load(args)
        with h5py.File(path("results.h5"), "r") as f:
            want = f["cases/small-g1/methods/bo-ei-post1/uncertainty/infarct_probability"][()]
        np.testing.assert_array_equal(data["values"], want)

    def test_an_estimate_files_probability(self):
        rng = np.random.default_rng(SEED + 1)
        with h5py.File(path("estimate.h5"), "w") as f:
            write_meta(f, "cardiobo.estimate")
            f.create_dataset("heart/nodes", data=rng.normal(0.0, 20.0, (N_NODES, 3)))
            f.create_dataset("heart/segment", data=rng.integers(1, 19, N_NODES).astype(np.int64))
            f.create_dataset("uncertainty/infarct_probability", data=rng.uniform(0.0, 1.0, N_NODES))
        self.assert_png(PLOT_FIELD, path("estimate_p.png"), path("estimate.h5"), "--quantity",
                        "infarct_probability")

    def test_an_estimate_files_best_theta(self):
        rng = np.random.default_rng(SEED + 2)
        best = rng.uniform(0.15, 0.5, N_NODES)
        with h5py.File(path("estimate_theta.h5"), "w") as f:
            write_meta(f, "cardiobo.estimate")
            f.create_dataset("heart/nodes", data=rng.normal(0.0, 20.0, (N_NODES, 3)))
            f.create_dataset("best/theta", data=best)
        self.assert_png(PLOT_FIELD, path("estimate_theta.png"), path("estimate_theta.h5"),
                        "--quantity", "theta")
        args = argparse.Namespace(input=path("estimate_theta.h5"), quantity="theta", field=0,
                                  case=None, method=None)
        np.testing.assert_array_equal(plot_field.load(args)["values"], best)

    def test_baselines_and_the_truth_have_none(self):
        line = self.assert_error(PLOT_FIELD, path("results.h5"), path("results.h5"), "--quantity",
                                 "infarct_probability", "--case", "small-g1", "--method", "fh")
        self.assertIn("no uncertainty", line)
        line = self.assert_error(PLOT_FIELD, path("results.h5"), path("results.h5"), "--quantity",
                                 "infarct_probability", "--case", "small-g1", "--method", "truth")
        self.assertIn("truth has none", line)


class PlotFieldStudyTests(ToolCase):
    def test_every_method_and_the_truth(self):
        for case in STUDY_CASES:
            for method in [m for m, _ in STUDY_METHODS] + ["truth"]:
                if _study_theta[(case, method)] is None:
                    continue
                with self.subTest(case=case, method=method):
                    self.assert_png(PLOT_FIELD, path(f"study_{case}_{method}.png"),
                                    path("results.h5"), "--case", case, "--method", method,
                                    "--views", "anterior,base")

    def test_quantity_theta_segment_and_scale(self):
        self.assert_png(PLOT_FIELD, path("study_theta.png"), path("results.h5"), "--quantity",
                        "theta", "--case", "small-g1", "--method", "fh", "--vmin", "0.15",
                        "--vmax", "0.5")
        self.assert_png(PLOT_FIELD, path("study_segment.png"), path("results.h5"), "--quantity",
                        "segment", "--case", "small-lateral")

    def test_values_are_the_runs_theta(self):
        for (case, method), theta in _study_theta.items():
            if theta is None:
                continue
            with self.subTest(case=case, method=method):
                args = argparse.Namespace(input=path("results.h5"), quantity="theta", field=0,
                                          case=case, method=method)
                data = plot_field.load(args)
                np.testing.assert_array_equal(data["values"], theta)
                self.assertEqual(data["nodes"].shape, (N_NODES, 3))
                self.assertIn(case, data["title"])
                self.assertIn(method, data["title"])
                want = (f"/cases/{case}/truth_theta" if method == "truth"
                        else f"/cases/{case}/methods/{method}/theta")
                self.assertEqual(data["dataset"], want)

    def test_missing_case(self):
        line = self.assert_error(PLOT_FIELD, path("results.h5"), path("results.h5"),
                                 "--case", "nope", "--method", "fs")
        self.assertIn("'nope'", line)
        self.assertIn("small-g1", line)  # the cases it has

    def test_missing_method(self):
        line = self.assert_error(PLOT_FIELD, path("results.h5"), path("results.h5"),
                                 "--case", "small-g1", "--method", "nope")
        self.assertIn("'nope'", line)
        self.assertIn("'small-g1'", line)
        self.assertIn("truth", line)

    def test_method_without_theta(self):
        line = self.assert_error(PLOT_FIELD, path("results.h5"), path("results.h5"),
                                 "--case", "small-lateral", "--method", "fs")
        self.assertIn("/cases/small-lateral/methods/fs", line)

    def test_case_and_method_needed(self):
        line = self.assert_error(PLOT_FIELD, path("results.h5"), path("results.h5"),
                                 "--method", "fs")
        self.assertIn("--case", line)
        line = self.assert_error(PLOT_FIELD, path("results.h5"), path("results.h5"),
                                 "--case", "small-g1")
        self.assertIn("--method", line)
        self.assert_error(PLOT_FIELD, path("results.h5"), path("results.h5"),
                          "--quantity", "activation", "--case", "small-g1", "--method", "fs")

    def test_case_for_other_files(self):
        line = self.assert_error(PLOT_FIELD, path("sim.h5"), path("sim.h5"), "--quantity", "theta",
                                 "--case", "small-g1", "--method", "fs")
        self.assertIn("results.h5", line)
        line = self.assert_error(PLOT_FIELD, path("run_fs.h5"), path("run_fs.h5"),
                                 "--quantity", "theta")
        self.assertIn("--case small-g1 --method fs", line)

    def test_quantity_still_required_for_heart_and_simulation_files(self):
        result = run(PLOT_FIELD, path("sim.h5"), "-o", path("no_quantity.png"))
        self.assertEqual(result.returncode, 2, result.stderr)
        self.assertIn("--quantity", result.stderr)
        self.assertFalse(os.path.exists(path("no_quantity.png")))


def main():
    suite = unittest.defaultTestLoader.loadTestsFromModule(sys.modules[__name__])
    result = unittest.TextTestRunner(verbosity=2).run(suite)
    failed = len(result.failures) + len(result.errors)
    passed = result.testsRun - failed - len(result.skipped)
    print(f"{passed} passed, {failed} failed")
    return 1 if failed or result.testsRun == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
