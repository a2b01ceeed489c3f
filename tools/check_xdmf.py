#!/usr/bin/python3
"""Checks that an XDMF file agrees with the HDF5 datasets it refers to.

For every DataItem with Format="HDF": the HDF5 file exists beside the .xdmf, the dataset exists,
its shape equals Dimensions and its element type matches NumberType/Precision. For every
ItemType="HyperSlab": the start/stride/count selection lies inside the dataset it selects from
and selects as many values as the HyperSlab's Dimensions hold.

Prints one line per problem and exits 1 if there is any, else prints "ok: N data items" and
exits 0 (N counts the HDF data items). Exit 2: usage error, or h5py missing.

Usage: /usr/bin/python3 tools/check_xdmf.py result.xdmf
(/usr/bin/python3 because it is the interpreter with Debian's python3-h5py.)
"""

import os
import sys
import xml.etree.ElementTree as ET

try:
    import h5py
    import numpy as np
except ImportError as error:
    print(f"check_xdmf: {error} (run with /usr/bin/python3, which has python3-h5py)")
    sys.exit(2)

# XDMF NumberType -> numpy dtype kind; "Char"/"UChar" are one-byte integers.
KINDS = {"Float": "f", "Int": "i", "UInt": "u", "Char": "i", "UChar": "u"}
# XDMF defaults (Xdmf 3 model): Float, 4 bytes; Char types are 1 byte whatever Precision says.
DEFAULT_PRECISION = {"Float": 4, "Int": 4, "UInt": 4, "Char": 1, "UChar": 1}


def dimensions(item):
    text = item.get("Dimensions", "").split()
    try:
        return tuple(int(d) for d in text)
    except ValueError:
        return None


def describe(item):
    return (item.text or "").strip() or f"<DataItem Dimensions=\"{item.get('Dimensions', '')}\">"


class Checker:
    def __init__(self, xdmf_path):
        self.xdmf_path = xdmf_path
        self.folder = os.path.dirname(os.path.abspath(xdmf_path))
        self.problems = []
        self.hdf_items = 0
        self.files = {}

    def problem(self, text):
        self.problems.append(f"{self.xdmf_path}: {text}")

    def open_h5(self, name):
        """The open HDF5 file (None if absent or unreadable, reported once) and its path."""
        path = os.path.join(self.folder, name)
        if path not in self.files:
            h5 = None
            if not os.path.isfile(path):
                self.problem(f"HDF5 file '{path}' does not exist")
            else:
                try:
                    h5 = h5py.File(path, "r")
                except OSError as error:
                    self.problem(f"'{path}' cannot be opened as HDF5: {error}")
            self.files[path] = h5
        return self.files[path], path

    def dataset(self, item):
        """The h5py dataset an HDF DataItem names, or None after reporting why not."""
        where = describe(item)
        file_name, colon, dataset_path = where.partition(":")
        if not colon or not file_name or not dataset_path:
            self.problem(f"'{where}': expected '<file>.h5:<dataset path>'")
            return None
        h5, path = self.open_h5(file_name)
        if h5 is None:
            return None
        node = h5.get(dataset_path)
        if node is None:
            self.problem(f"'{where}': dataset '{dataset_path}' does not exist in '{path}'")
            return None
        if not isinstance(node, h5py.Dataset):
            self.problem(f"'{where}': '{dataset_path}' is a group, not a dataset")
            return None
        return node

    def check_hdf(self, item):
        self.hdf_items += 1
        where = describe(item)
        data = self.dataset(item)
        if data is None:
            return None
        dims = dimensions(item)
        if dims is None:
            self.problem(f"'{where}': Dimensions '{item.get('Dimensions')}' are not integers")
        elif dims != data.shape:
            shape = " ".join(str(d) for d in data.shape)
            self.problem(f"'{where}': Dimensions \"{item.get('Dimensions')}\" but the dataset's shape is \"{shape}\"")
        number = item.get("NumberType", item.get("DataType", "Float"))
        if number not in KINDS:
            self.problem(f"'{where}': unknown NumberType '{number}'")
            return data
        precision = item.get("Precision", str(DEFAULT_PRECISION[number]))
        if number in ("Char", "UChar"):
            precision = "1"
        if not precision.isdigit():
            self.problem(f"'{where}': Precision '{precision}' is not an integer")
            return data
        precision = int(precision)
        dtype = data.dtype
        if dtype.kind != KINDS[number] or dtype.itemsize != precision:
            self.problem(f"'{where}': NumberType {number} Precision {precision} but the dataset holds {dtype}")
        return data

    def check_hyperslab(self, item):
        children = item.findall("DataItem")
        label = f"HyperSlab \"{item.get('Dimensions', '')}\""
        if len(children) != 2:
            self.problem(f"{label}: expected 2 DataItems (selection, data), found {len(children)}")
            for child in children:
                self.check_item(child)
            return
        selection, source = children
        self.check_item(selection)
        data = self.check_item(source)
        try:
            values = [int(v) for v in (selection.text or "").split()]
        except ValueError:
            self.problem(f"{label}: selection '{(selection.text or '').strip()}' is not integers")
            return
        # The source's shape: from the dataset when it is HDF, else from its Dimensions.
        shape = data.shape if data is not None else dimensions(source)
        if shape is None:
            return
        rank = len(shape)
        if len(values) != 3 * rank:
            self.problem(f"{label}: selection has {len(values)} numbers, expected 3 x rank {rank} = {3 * rank}")
            return
        start, stride, count = values[:rank], values[rank:2 * rank], values[2 * rank:]
        for axis in range(rank):
            last = start[axis] + (count[axis] - 1) * stride[axis]
            if start[axis] < 0 or stride[axis] < 1 or count[axis] < 1 or last >= shape[axis]:
                self.problem(f"{label} of '{describe(source)}': axis {axis} selects start {start[axis]} stride "
                             f"{stride[axis]} count {count[axis]}, outside 0..{shape[axis] - 1}")
        dims = dimensions(item)
        if dims is not None and int(np.prod(dims)) != int(np.prod(count)):
            self.problem(f"{label}: selects {int(np.prod(count))} values but its Dimensions hold {int(np.prod(dims))}")

    def check_item(self, item):
        """Checks a DataItem and what it contains; returns its h5py dataset when it is HDF."""
        if item.get("ItemType") == "HyperSlab":
            self.check_hyperslab(item)
            return None
        if item.get("Format", "XML") == "HDF":
            return self.check_hdf(item)
        for child in item.findall("DataItem"):
            self.check_item(child)
        return None

    def run(self):
        try:
            root = ET.parse(self.xdmf_path).getroot()
        except (ET.ParseError, OSError) as error:
            self.problem(f"cannot parse: {error}")
            return
        # Visit only outermost DataItems; check_item descends into nested ones itself.
        pending = [root]
        while pending:
            element = pending.pop()
            for child in element:
                if child.tag == "DataItem":
                    self.check_item(child)
                else:
                    pending.append(child)

    def close(self):
        for h5 in self.files.values():
            if h5 is not None:
                h5.close()


def main(argv):
    if len(argv) != 2:
        print("usage: check_xdmf.py FILE.xdmf")
        return 2
    checker = Checker(argv[1])
    try:
        checker.run()
    finally:
        checker.close()
    for line in checker.problems:
        print(line)
    if checker.problems:
        return 1
    print(f"ok: {checker.hdf_items} data items")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
