#!/usr/bin/python3
"""Open a hexforge .vtu or Exodus file with VTK's own readers and check it.

Usage: vtk_check.py FILE NPOINTS NCELLS [--arrays a,b,...] [--rewrite DIR] [--box-side-sets]

Checks that VTK reads NPOINTS points and NCELLS cells, all VTK_HEXAHEDRON, that every hex has a
positive volume (vtkMeshQuality, Verdict) and a positive minimum corner Jacobian, and that the
named cell-data arrays exist. With --box-side-sets (Exodus of an axis-aligned box whose patches are
numbered -x, +x, -y, +y, -z, +z) every side set "patch_<p>", as VTK reads it, must lie on its box
side and its faces must point out of the box. With --rewrite (vtu only) it saves the grid again in the encodings
VTK writes (ascii, inline base64, appended raw and base64, UInt32 and UInt64 headers) so the C++
reader can be tested on files a real writer produced. Exit code 0 = all good; messages on stderr.
"""
import os
import sys
import types


def fail(msg):
    sys.stderr.write('vtk_check: ' + msg + '\n')
    sys.exit(1)


def check_box_side_sets(vtk, path, bounds):
    r = vtk.vtkExodusIIReader()
    r.SetFileName(path)
    r.UpdateInformation()
    side = vtk.vtkExodusIIReader.SIDE_SET
    for k in range(r.GetNumberOfObjects(side)):
        r.SetObjectStatus(side, k, 1)
    r.SetObjectStatus(vtk.vtkExodusIIReader.ELEM_BLOCK, 0, 0)
    r.Update()
    it = r.GetOutput().NewIterator()
    it.InitTraversal()
    seen = 0
    while not it.IsDoneWithTraversal():
        name = it.GetCurrentMetaData().Get(vtk.vtkCompositeDataSet.NAME())
        d = it.GetCurrentDataObject()
        it.GoToNextItem()
        if not name.startswith('patch_'):
            continue
        seen += 1
        p = int(name[6:])
        axis, upper = p // 2, p % 2
        target = bounds[2 * axis + upper]
        for c in range(d.GetNumberOfCells()):
            ids = d.GetCell(c).GetPointIds()
            pts = [d.GetPoint(ids.GetId(j)) for j in range(ids.GetNumberOfIds())]
            if any(abs(q[axis] - target) > 1e-12 for q in pts):
                fail('side set %s face %d is not on its box side: %s' % (name, c, pts))
            a = [pts[2][j] - pts[0][j] for j in range(3)]
            b = [pts[3][j] - pts[1][j] for j in range(3)]
            normal = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
            if normal[axis] * (1 if upper else -1) <= 0:
                fail('side set %s face %d points into the box' % (name, c))
    if seen != 6:
        fail('expected 6 side sets patch_0..patch_5, VTK read %d' % seen)
    print('side sets on their box sides, outward')


def load_vtk():
    """The few VTK classes used, imported module by module (import vtk loads all of VTK: slow)."""
    try:
        from vtkmodules.vtkCommonDataModel import VTK_HEXAHEDRON, vtkCompositeDataSet
        from vtkmodules.vtkFiltersCore import vtkAppendFilter
        from vtkmodules.vtkFiltersVerdict import vtkMeshQuality
        from vtkmodules.vtkIOExodus import vtkExodusIIReader
        from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader, vtkXMLUnstructuredGridWriter
    except ImportError as e:
        fail('VTK for python is missing (%s): apt-get install python3-vtk9' % e)
    return types.SimpleNamespace(**{k: v for k, v in locals().items() if k != 'e'})


def main(argv):
    vtk = load_vtk()
    if len(argv) < 4:
        fail(__doc__)
    path, npoints, ncells = argv[1], int(argv[2]), int(argv[3])
    arrays, rewrite, box_side_sets = [], None, False
    i = 4
    while i < len(argv):
        if argv[i] == '--arrays':
            arrays = [a for a in argv[i + 1].split(',') if a]
            i += 2
        elif argv[i] == '--box-side-sets':
            box_side_sets = True
            i += 1
        elif argv[i] == '--rewrite':
            rewrite = argv[i + 1]
            i += 2
        else:
            fail('unknown argument ' + argv[i])
    if path.endswith('.vtu'):
        r = vtk.vtkXMLUnstructuredGridReader()
        r.SetFileName(path)
        r.Update()
        if r.GetErrorCode() != 0:
            fail('vtkXMLUnstructuredGridReader reported error code %d' % r.GetErrorCode())
        grid = r.GetOutput()
    else:
        r = vtk.vtkExodusIIReader()
        r.SetFileName(path)
        r.UpdateInformation()
        r.SetAllArrayStatus(vtk.vtkExodusIIReader.ELEM_BLOCK, 1)
        for k in range(r.GetNumberOfElementResultArrays()):
            r.SetElementResultArrayStatus(r.GetElementResultArrayName(k), 1)
        r.Update()
        append = vtk.vtkAppendFilter()  # the element blocks, as one grid
        it = r.GetOutput().NewIterator()
        it.InitTraversal()
        while not it.IsDoneWithTraversal():
            append.AddInputData(it.GetCurrentDataObject())
            it.GoToNextItem()
        append.Update()
        grid = append.GetOutput()
        nsets = r.GetNumberOfObjects(vtk.vtkExodusIIReader.NODE_SET)
        ssets = r.GetNumberOfObjects(vtk.vtkExodusIIReader.SIDE_SET)
        print('exodus node sets %d side sets %d' % (nsets, ssets))
        if box_side_sets:
            check_box_side_sets(vtk, path, grid.GetBounds())
    if grid is None or grid.GetNumberOfPoints() != npoints:
        fail('expected %d points, VTK read %s' % (npoints, grid.GetNumberOfPoints() if grid else None))
    if grid.GetNumberOfCells() != ncells:
        fail('expected %d cells, VTK read %d' % (ncells, grid.GetNumberOfCells()))
    for c in range(ncells):
        if grid.GetCellType(c) != vtk.VTK_HEXAHEDRON:
            fail('cell %d has VTK type %d, not a hexahedron' % (c, grid.GetCellType(c)))
    for name in arrays:
        if grid.GetCellData().GetArray(name) is None:
            fail('cell data array %s missing' % name)
    for measure in ('Volume', 'Jacobian'):
        q = vtk.vtkMeshQuality()
        q.SetInputData(grid)
        getattr(q, 'SetHexQualityMeasureTo' + measure)()
        q.Update()
        a = q.GetOutput().GetCellData().GetArray('Quality')
        worst = min((a.GetValue(c) for c in range(ncells)), default=1.0)
        if not worst > 0:
            fail('a hex has non-positive %s %g: wrong node order' % (measure, worst))
        print('min %s %g' % (measure, worst))
    if rewrite:
        os.makedirs(rewrite, exist_ok=True)
        variants = [('ascii', 'Ascii', False, 64), ('binary32', 'Binary', False, 32),
                    ('appended64', 'Appended', False, 64), ('appended_b64_32', 'Appended', True, 32),
                    ('binary64', 'Binary', False, 64)]
        for name, mode, encode, header in variants:
            w = vtk.vtkXMLUnstructuredGridWriter()
            w.SetInputData(grid)
            w.SetFileName(os.path.join(rewrite, name + '.vtu'))
            getattr(w, 'SetDataModeTo' + mode)()
            w.SetCompressorTypeToNone()
            w.SetEncodeAppendedData(1 if encode else 0)
            getattr(w, 'SetHeaderTypeToUInt%d' % header)()
            if w.Write() != 1:
                fail('vtkXMLUnstructuredGridWriter failed for ' + name)
        w = vtk.vtkXMLUnstructuredGridWriter()
        w.SetInputData(grid)
        w.SetFileName(os.path.join(rewrite, 'zlib.vtu'))
        w.SetCompressorTypeToZLib()
        w.Write()
    print('ok')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
