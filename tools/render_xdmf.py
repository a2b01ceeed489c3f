"""Renders a cardiobo XDMF file in ParaView, coloured by one of its node arrays, to a PNG.

Opens FILE.xdmf with ParaView's Xdmf3 reader (the one ParaView's File > Open uses for .xdmf), the
way a user would, and reports what it read: cells, points and the arrays of each block. It fails
(exit code 1, one line) when the reader finds no cells, when the array is absent, or when the
image is blank, so that an XDMF ParaView cannot draw is caught before a user opens it.

Usage (pvbatch or pvpython, from Debian's paraview / python3-paraview; without a display, under
xvfb-run):
  xvfb-run -a pvbatch tools/render_xdmf.py est.xdmf --array theta_estimate -o est.png
  pvbatch tools/render_xdmf.py sim.xdmf --array activation_ms -o act.png
"""

import argparse
import os
import sys

PROG = "render_xdmf.py"


def fail(message):
    print(f"{PROG}: {message}", file=sys.stderr)
    sys.exit(1)


def grid_sizes(data):
    """(name, cells, points) of a dataset, or of each grid of a multiblock (the reader leaves
    grids unnamed: they are numbered in the XDMF's order)."""
    from vtkmodules.vtkCommonDataModel import vtkCompositeDataSet
    if not data.IsA("vtkCompositeDataSet"):
        return [("grid", data.GetNumberOfCells(), data.GetNumberOfPoints())]
    sizes = []
    iterator = data.NewIterator()
    iterator.InitTraversal()
    while not iterator.IsDoneWithTraversal():
        block = iterator.GetCurrentDataObject()
        meta = iterator.GetCurrentMetaData()
        name = (meta.Get(vtkCompositeDataSet.NAME()) if meta.Has(vtkCompositeDataSet.NAME())
                else f"{len(sizes) + 1} (in the file's order)")
        sizes.append((name, block.GetNumberOfCells(), block.GetNumberOfPoints()))
        iterator.GoToNextItem()
    return sizes


def main():
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("xdmf", metavar="FILE.xdmf")
    parser.add_argument("--array", required=True, help="node array to colour by, e.g. theta")
    parser.add_argument("-o", "--output", required=True, metavar="IMAGE.png")
    parser.add_argument("--size", default="640x480", help="image size WxH (default %(default)s)")
    args = parser.parse_args()
    if not os.path.isfile(args.xdmf):
        fail(f"{args.xdmf}: no such file")
    try:
        from paraview import simple
    except ImportError as error:
        fail(f"{error} (run with pvbatch or pvpython)")

    # An absolute name: the reader resolves the HDF5 file against the XDMF file's folder.
    reader = simple.Xdmf3ReaderS(FileName=[os.path.abspath(args.xdmf)])
    reader.UpdatePipeline()
    arrays = sorted(reader.PointData.keys())
    blocks = grid_sizes(simple.servermanager.Fetch(reader))
    print(f"{args.xdmf}: " + "; ".join(f"{name} {cells} cells, {points} points"
                                       for name, cells, points in blocks)
          + f"; node arrays: {', '.join(arrays)}")
    for name, cells, points in blocks:
        if cells == 0:
            fail(f"{args.xdmf}: ParaView reads no cells in grid '{name}' ({points} points; "
                 "nothing of it would be drawn)")
    if args.array not in arrays:
        fail(f"{args.xdmf}: no node array '{args.array}' (has {', '.join(arrays)})")

    width, height = (int(v) for v in args.size.split("x"))
    view = simple.CreateRenderView()
    view.OrientationAxesVisibility = 0
    display = simple.Show(reader, view)
    simple.ColorBy(display, ("POINTS", args.array))
    display.RescaleTransferFunctionToDataRange(True)
    view.ResetCamera()
    temporary = args.output + ".tmp.png"
    simple.SaveScreenshot(temporary, view, ImageResolution=[width, height])

    # A drawn heart covers part of the background, which the image's corner pixel shows.
    image = simple.PNGSeriesReader(FileNames=[temporary])
    image.UpdatePipeline()
    data = simple.servermanager.Fetch(image)
    scalars = data.GetPointData().GetScalars()
    components = min(3, scalars.GetNumberOfComponents())
    background = [scalars.GetComponent(0, c) for c in range(components)]
    coloured = sum(1 for k in range(scalars.GetNumberOfTuples())
                   if any(abs(scalars.GetComponent(k, c) - background[c]) > 8 for c in range(components)))
    share = coloured / scalars.GetNumberOfTuples()
    if share < 0.01:
        os.remove(temporary)
        fail(f"{args.xdmf}: the image is blank ({100 * share:.2f}% of pixels drawn)")
    os.replace(temporary, args.output)
    print(f"wrote {args.output}: {100 * share:.1f}% of pixels drawn")


if __name__ == "__main__":
    main()
