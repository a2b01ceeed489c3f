#!/usr/bin/python3
"""Tests of tools/plot_ecg.py and tools/plot_field.py on tiny synthetic HDF5 files.

The files are made here with h5py in a temporary folder: a heart file (cardiobo.heart) and a
simulation file (cardiobo.simulation) with a few dozen nodes, 3 electrodes named A01 A02 P01,
12-lead data and two fields, filled from a fixed, printed seed. Making real ones needs the built
program and ~40 s, so the layout here follows docs/file-formats.md and `cardiobo simulate`.

Checked: each tool writes a PNG (non-empty, PNG signature, no NAME.tmp.png left), and each bad
input (missing file, not HDF5, wrong /meta schema, missing dataset, field index out of range)
exits 1 with exactly one stderr line "TOOL: FILE: ..." naming the file and writes nothing.

Run: /usr/bin/python3 tests/python/test_plot_tools.py   (prints "N passed, N failed")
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
    print(f"test_plot_tools: {error} (run with /usr/bin/python3, which has h5py)")
    sys.exit(1)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PLOT_ECG = os.path.join(ROOT, "tools", "plot_ecg.py")
PLOT_FIELD = os.path.join(ROOT, "tools", "plot_field.py")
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


def setUpModule():
    global _folder
    _folder = tempfile.TemporaryDirectory(prefix="cardiobo_plot_test_")
    rng = np.random.default_rng(SEED)
    print(f"seed {SEED}, files in {_folder.name}")
    make_heart(path("heart.h5"), rng)
    make_heart(path("heart_no_depth.h5"), rng, with_depth=False)
    make_simulation(path("sim.h5"), rng)
    make_simulation(path("measured.h5"), rng, schema="cardiobo.measured", fields=1)
    make_simulation(path("no_ecg12.h5"), rng, drop="/fields/0/ecg12")
    make_simulation(path("no_activation.h5"), rng, drop="/fields/0/activation_ms")
    make_simulation(path("theta_schema.h5"), rng, schema="cardiobo.theta")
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


def main():
    suite = unittest.defaultTestLoader.loadTestsFromModule(sys.modules[__name__])
    result = unittest.TextTestRunner(verbosity=2).run(suite)
    failed = len(result.failures) + len(result.errors)
    passed = result.testsRun - failed - len(result.skipped)
    print(f"{passed} passed, {failed} failed")
    return 1 if failed or result.testsRun == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
