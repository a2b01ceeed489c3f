"""Shared by the cardiobo plotting tools: opening cardiobo HDF5 files with their schema checked,
one-line errors naming the file, the runs and hearts of `cardiobo experiment` (docs/file-formats.md,
"Study files"), and PNG output written to a temporary name and renamed."""

import os

import h5py
import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after choosing the backend)

NEWEST_SCHEMA_VERSION = 1
STUDY_RUN_SCHEMA = "cardiobo.study-run"    # DIR/runs/<case>/<method>.h5
EXPERIMENT_SCHEMA = "cardiobo.experiment"  # DIR/results.h5


class PlotError(Exception):
    """A problem with one named file; main() prints it as one line."""

    def __init__(self, path, problem):
        super().__init__(f"{path}: {problem}")


def text(value):
    return value.decode() if isinstance(value, bytes) else str(value)


def open_cardiobo(path, schemas):
    """Opens an HDF5 file and checks /meta@schema is one of schemas; returns (file, schema)."""
    if not os.path.exists(path):
        raise PlotError(path, "no such file")
    if os.path.isdir(path):
        raise PlotError(path, "is a folder, not an HDF5 file")
    try:
        is_hdf5 = h5py.is_hdf5(path)
    except OSError as error:
        raise PlotError(path, f"cannot read: {error}")
    if not is_hdf5:
        raise PlotError(path, "not an HDF5 file")
    try:
        f = h5py.File(path, "r")
    except OSError as error:
        raise PlotError(path, f"cannot open as HDF5: {error}")
    if "meta" not in f or "schema" not in f["meta"].attrs:
        f.close()
        raise PlotError(path, "not a cardiobo file (no /meta schema attribute)")
    schema = text(f["meta"].attrs["schema"])
    if schema not in schemas:
        f.close()
        raise PlotError(path, f"schema is '{schema}', expected " +
                        " or ".join(f"'{s}'" for s in schemas))
    version = f["meta"].attrs.get("schema_version", 1)
    if int(np.asarray(version).ravel()[0]) > NEWEST_SCHEMA_VERSION:
        f.close()
        raise PlotError(path, f"{schema} version {int(version)} is newer than this tool reads "
                              f"(1..{NEWEST_SCHEMA_VERSION})")
    return f, schema


def dataset(f, path, name, shape=None):
    """Reads dataset name of file f (opened from path) as an array; shape is a tuple with None for
    'any length' (checked, not coerced). Strings come back as str."""
    if name.lstrip("/") not in f or not isinstance(f[name], h5py.Dataset):
        raise PlotError(path, f"missing dataset {name}")
    node = f[name]
    data = node.asstr()[()] if h5py.check_string_dtype(node.dtype) else node[()]
    if shape is not None:
        ok = np.ndim(data) == len(shape) and all(want is None or want == got
                                                 for want, got in zip(shape, np.shape(data)))
        if not ok:
            want = " x ".join("n" if s is None else str(s) for s in shape)
            raise PlotError(path, f"{name}: shape {list(np.shape(data))}, expected [{want}]")
    return data


def number_attribute(attrs, name):
    """A float attribute, or None when absent."""
    if name not in attrs:
        return None
    return float(np.asarray(attrs[name]).ravel()[0])


def string_attribute(attrs, name, default=""):
    return text(attrs[name]) if name in attrs else default


def read_hierarchy(f, path, name):
    """FH's tree progress (the group name: level, partition, nodes, split, theta), m entries each."""
    level = dataset(f, path, f"{name}/level", (None,)).astype(int)
    m = len(level)
    return {
        "level": level,
        "partition": dataset(f, path, f"{name}/partition", (m,)).astype(int),
        "nodes": dataset(f, path, f"{name}/nodes", (m,)).astype(float),
        "split": dataset(f, path, f"{name}/split", (m,)).astype(int) != 0,
        "theta": dataset(f, path, f"{name}/theta", (m,)).astype(float),
    }


def read_run(f, path, group="/", method=None, nodes=None, evaluations=True):
    """One run (case x method) of `cardiobo experiment`, the same for every method: the root of a
    cardiobo.study-run file (group "/") or /cases/<case>/methods/<method> of results.h5. Returns
    its attributes (metrics None where absent), theta (best estimate, None without an evaluation;
    length nodes where given) and hierarchy (FH, else None); with evaluations, also values (f per
    evaluation), stage (BO iteration, 0, or hierarchy level) and parameter_count (the
    method's dimension at each evaluation; None where absent). method is the
    name to use when the run has no @method attribute."""
    prefix = "" if group.strip("/") == "" else "/" + group.strip("/")
    attrs = f[group].attrs
    run = {
        "method": string_attribute(attrs, "method", method or ""),
        "kind": string_attribute(attrs, "kind"),
        "case": string_attribute(attrs, "case"),
        "heart": string_attribute(attrs, "heart"),
        "segments": string_attribute(attrs, "segments"),
        "options": string_attribute(attrs, "options"),
        "stop_reason": string_attribute(attrs, "stop_reason"),
        "finished": number_attribute(attrs, "finished"),
        "budget": number_attribute(attrs, "budget"),
        "evaluations": number_attribute(attrs, "evaluations"),
        "seconds": number_attribute(attrs, "seconds"),
        "dice": number_attribute(attrs, "dice"),
        "rmse": number_attribute(attrs, "rmse"),
        "theta": (dataset(f, path, f"{prefix}/theta", (nodes,)).astype(float)
                  if f"{prefix}/theta".lstrip("/") in f else None),
        "hierarchy": (read_hierarchy(f, path, f"{prefix}/hierarchy")
                      if f"{prefix}/hierarchy".lstrip("/") in f else None),
    }
    if evaluations:
        run["values"] = dataset(f, path, f"{prefix}/values", (None,)).astype(float)
        n = len(run["values"])
        run["stage"] = (dataset(f, path, f"{prefix}/stage", (n,)).astype(int)
                        if f"{prefix}/stage".lstrip("/") in f else None)
        run["parameter_count"] = (dataset(f, path, f"{prefix}/parameter_count", (n,)).astype(int)
                                  if f"{prefix}/parameter_count".lstrip("/") in f else None)
    return run


def read_heart_nodes(f, path, heart, min_nodes=1, with_segment=True):
    """(nodes N x 3, segment N or None) of /hearts/<heart> in results.h5 (cardiobo.experiment);
    segment is None where absent or not asked for."""
    nodes = dataset(f, path, f"/hearts/{heart}/nodes", (None, 3)).astype(float)
    n = len(nodes)
    if n < min_nodes:
        raise PlotError(path, f"/hearts/{heart}/nodes: {n} nodes, need at least {min_nodes}")
    if not np.all(np.isfinite(nodes)):
        raise PlotError(path, f"/hearts/{heart}/nodes holds NaN or Inf")
    segment = (dataset(f, path, f"/hearts/{heart}/segment", (n,)).astype(int)
               if with_segment and f"hearts/{heart}/segment" in f else None)
    return nodes, segment


def save_png(fig, output, dpi):
    """Writes OUTPUT via OUTPUT-without-.png + '.tmp.png', then renames it into place."""
    folder = os.path.dirname(os.path.abspath(output))
    if not os.path.isdir(folder):
        plt.close(fig)
        raise PlotError(output, f"folder {os.path.dirname(output) or '.'} does not exist")
    if os.path.isdir(output):
        plt.close(fig)
        raise PlotError(output, "is a folder")
    stem = output[:-4] if output.lower().endswith(".png") else output
    tmp = stem + ".tmp.png"
    try:
        fig.savefig(tmp, format="png", dpi=dpi)
        os.replace(tmp, output)
    except OSError as error:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise PlotError(output, f"cannot write: {error.strerror or error}")
    finally:
        plt.close(fig)
