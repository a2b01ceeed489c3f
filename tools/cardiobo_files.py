"""Shared by the cardiobo plotting tools: opening cardiobo HDF5 files with their schema checked,
one-line errors naming the file, and PNG output written to a temporary name and renamed."""

import os

import h5py
import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after choosing the backend)

NEWEST_SCHEMA_VERSION = 1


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
