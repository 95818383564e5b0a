"""Reads one wall VTU with the real VTK library and prints what it found.

usage: python3 read_walls_vtk.py FILE.vtu

Output lines (floats as Python repr, which round-trips exactly):
  GRID npoints ncells
  POINT x y z                 one per point
  CELL type i j k wall        one per cell: VTK cell type, point ids, cell data `wall`
"""
import sys

try:
    import vtk  # noqa: F401
except ImportError as e:  # pragma: no cover
    print("MISSING-VTK", e)
    sys.exit(3)
from vtkmodules.vtkCommonCore import vtkOutputWindow, vtkStringOutputWindow
from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader


def main():
    # the reader reports a broken file on its output window, not always in its error code:
    # collect what it says and fail on any error or warning
    log = vtkStringOutputWindow()
    vtkOutputWindow.SetInstance(log)
    r = vtkXMLUnstructuredGridReader()
    r.SetFileName(sys.argv[1])
    r.Update()
    said = log.GetOutput()
    if r.GetErrorCode() != 0 or "ERR" in said or "Error" in said or "Warning" in said:
        raise SystemExit("VTK reader error %d on %s: %s" % (r.GetErrorCode(), sys.argv[1], said))
    g = r.GetOutput()
    if g.GetPoints() is None and g.GetNumberOfPoints() > 0:
        raise SystemExit("no points in " + sys.argv[1])
    if g.GetCellData().GetArray("wall") is None or g.GetCellData().GetArray("force") is None:
        raise SystemExit("cell data `wall` or `force` missing in " + sys.argv[1])
    print("GRID", g.GetNumberOfPoints(), g.GetNumberOfCells())
    for k in range(g.GetNumberOfPoints()):
        print("POINT", " ".join(repr(x) for x in g.GetPoint(k)))
    wall = g.GetCellData().GetArray("wall")
    for c in range(g.GetNumberOfCells()):
        cell = g.GetCell(c)
        ids = [cell.GetPointId(i) for i in range(cell.GetNumberOfPoints())]
        print("CELL", g.GetCellType(c), " ".join(str(i) for i in ids), int(wall.GetTuple1(c)))


main()
