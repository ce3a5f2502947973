#!/usr/bin/env python3
"""Writes workpiece.vtu: the hex mesh of a square billet after an upsetting step (the remeshing case).

A 12 x 12 x 10 block mesh of [-1, 1]^2 x [0, 2] is compressed to 65 % of its height between flat
dies, its free sides barrel outwards (most at mid-height), it is sheared slightly by the dies'
offset, and its interior nodes are perturbed as a forming simulation leaves them. The die faces
z = 0 and z = 1.3 stay planar. Plain Python (no packages), ASCII VTU, VTK corner order."""
import math

NX, NY, NZ = 12, 12, 10
HEIGHT_RATIO = 0.65


def deform(x, y, z, interior):
    t = z / 2.0                                   # 0 at the lower die, 1 at the upper one
    bulge = (1.0 / math.sqrt(HEIGHT_RATIO)) * (0.86 + 0.28 * math.sin(math.pi * t))
    X, Y, Z = x * bulge, y * bulge, HEIGHT_RATIO * z
    X += 0.08 * Z                                 # die offset
    if interior:                                  # what a forming simulation leaves inside
        X += 0.03 * math.sin(3.0 * y + 2.0 * z)
        Y += 0.03 * math.sin(2.0 * x - 3.0 * z)
        Z += 0.02 * math.sin(2.5 * x + 2.5 * y)
    return X, Y, Z


def main():
    pts, index = [], {}
    for k in range(NZ + 1):
        for j in range(NY + 1):
            for i in range(NX + 1):
                x, y, z = -1.0 + 2.0 * i / NX, -1.0 + 2.0 * j / NY, 2.0 * k / NZ
                interior = 0 < i < NX and 0 < j < NY and 0 < k < NZ
                index[(i, j, k)] = len(pts)
                pts.append(deform(x, y, z, interior))
    hexes = []
    for k in range(NZ):
        for j in range(NY):
            for i in range(NX):
                n = lambda a, b, c: index[(i + a, j + b, k + c)]
                hexes.append([n(0, 0, 0), n(1, 0, 0), n(1, 1, 0), n(0, 1, 0),
                              n(0, 0, 1), n(1, 0, 1), n(1, 1, 1), n(0, 1, 1)])
    with open("workpiece.vtu", "w") as f:
        f.write('<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian">\n')
        f.write(f'<UnstructuredGrid><Piece NumberOfPoints="{len(pts)}" NumberOfCells="{len(hexes)}">\n')
        f.write('<Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">\n')
        for p in pts:
            f.write("%.12g %.12g %.12g\n" % p)
        f.write('</DataArray></Points>\n<Cells>\n<DataArray type="Int64" Name="connectivity" format="ascii">\n')
        for h in hexes:
            f.write(" ".join(map(str, h)) + "\n")
        f.write('</DataArray>\n<DataArray type="Int64" Name="offsets" format="ascii">\n')
        f.write(" ".join(str(8 * (c + 1)) for c in range(len(hexes))) + "\n")
        f.write('</DataArray>\n<DataArray type="UInt8" Name="types" format="ascii">\n')
        f.write(" ".join("12" for _ in hexes) + "\n")
        f.write('</DataArray>\n</Cells>\n</Piece></UnstructuredGrid>\n</VTKFile>\n')


if __name__ == "__main__":
    main()
