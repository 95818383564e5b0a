"""Reads dem's PVD and VTU output with the real VTK library and prints what it found.

usage: python3 read_vtk.py OUTPUT_DIR

Output lines (floats as Python repr, which round-trips exactly):
  PVD particles N                       number of datasets in particles.pvd
  FILE name timestep npoints ncells     one per particle dataset, followed by its rows
  ROW id radius vx vy vz wx wy wz fx fy fz material coordination
  WALLS name npoints ncells celltype    one per dataset in walls.pvd
"""
import os
import sys

try:
    import vtk  # noqa: F401
except ImportError as e:  # pragma: no cover
    print("MISSING-VTK", e)
    sys.exit(3)
from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader
from vtkmodules.vtkIOXMLParser import vtkXMLDataParser


def pvd_entries(path):
    """(timestep, file) of every DataSet, parsed with VTK's own XML parser."""
    p = vtkXMLDataParser()
    p.SetFileName(path)
    if not p.Parse():
        raise SystemExit("VTK could not parse " + path)
    root = p.GetRootElement()
    assert root.GetName() == "VTKFile", root.GetName()
    assert root.GetAttribute("type") == "Collection"
    coll = root.FindNestedElementWithName("Collection")
    out = []
    for i in range(coll.GetNumberOfNestedElements()):
        e = coll.GetNestedElement(i)
        if e.GetName() == "DataSet":
            out.append((float(e.GetAttribute("timestep")), e.GetAttribute("file")))
    return out


def read(path):
    r = vtkXMLUnstructuredGridReader()
    r.SetFileName(path)
    r.Update()
    if r.GetErrorCode() != 0:
        raise SystemExit("VTK reader error %d on %s" % (r.GetErrorCode(), path))
    return r.GetOutput()


def main():
    d = sys.argv[1]
    parts = pvd_entries(os.path.join(d, "particles.pvd"))
    print("PVD particles", len(parts))
    for t, f in parts:
        g = read(os.path.join(d, f))
        pd = g.GetPointData()
        arrays = {pd.GetArrayName(i): pd.GetArray(i) for i in range(pd.GetNumberOfArrays())}
        for name in ["id", "radius", "velocity", "angular_velocity", "force", "material", "coordination"]:
            if name not in arrays:
                raise SystemExit("array %s missing in %s" % (name, f))
        print("FILE", f, repr(t), g.GetNumberOfPoints(), g.GetNumberOfCells())
        for k in range(g.GetNumberOfPoints()):
            v = arrays["velocity"].GetTuple3(k)
            w = arrays["angular_velocity"].GetTuple3(k)
            fo = arrays["force"].GetTuple3(k)
            row = [int(arrays["id"].GetTuple1(k)), arrays["radius"].GetTuple1(k)]
            row += list(v) + list(w) + list(fo)
            row += [int(arrays["material"].GetTuple1(k)), int(arrays["coordination"].GetTuple1(k))]
            print("ROW", " ".join(repr(x) for x in row))
    wpvd = os.path.join(d, "walls.pvd")
    if os.path.exists(wpvd):
        for t, f in pvd_entries(wpvd):
            g = read(os.path.join(d, f))
            ct = g.GetCellType(0) if g.GetNumberOfCells() > 0 else -1
            print("WALLS", f, g.GetNumberOfPoints(), g.GetNumberOfCells(), ct)


main()
