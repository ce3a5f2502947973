#!/usr/bin/python3
"""Open a hexforge .msh with the gmsh executable and check it.

Usage: gmsh_check.py FILE NNODES NHEXES NQUADS NPATCHES WORKDIR

Runs gmsh (1) with Plugin(AnalyseMeshQuality) to get gmsh's own minimum Jacobian determinant of
the hexes, which must be positive, and (2) to re-save the mesh as MSH 2.2, which is parsed to
check the node, hex and boundary-quad counts and that the quads sit in NPATCHES physical surface
groups plus one physical volume. Exit code 0 = all good; messages on stderr.
"""
import os
import re
import shutil
import subprocess
import sys


def fail(msg):
    sys.stderr.write('gmsh_check: ' + msg + '\n')
    sys.exit(1)


def run(args, cwd):
    p = subprocess.run(args, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       universal_newlines=True, timeout=120)
    if p.returncode != 0 or 'Error' in p.stdout:
        fail('%s failed (%d):\n%s' % (' '.join(args), p.returncode, p.stdout))
    return p.stdout


def main(argv):
    gmsh = shutil.which('gmsh')
    if gmsh is None:
        fail('gmsh is not installed: apt-get install gmsh')
    if len(argv) != 7:
        fail(__doc__)
    path = os.path.abspath(argv[1])
    nnodes, nhexes, nquads, npatches = (int(a) for a in argv[2:6])
    work = argv[6]
    os.makedirs(work, exist_ok=True)
    geo = os.path.join(work, 'check.geo')
    with open(geo, 'w') as f:
        f.write('Merge "%s";\n' % path)
        f.write('Plugin(AnalyseMeshQuality).JacobianDeterminant = 1;\n')
        f.write('Plugin(AnalyseMeshQuality).CreateView = 0;\n')
        f.write('Plugin(AnalyseMeshQuality).Run;\n')
    out = run([gmsh, geo, '-parse_and_exit'], work)
    m = re.search(r'minJ\s*=\s*([-+0-9.eE]+),', out)
    if nhexes and not m:
        fail('gmsh printed no Jacobian statistics:\n' + out)
    if m:
        if not float(m.group(1)) > 0:
            fail('gmsh finds a hex with minimum Jacobian %s <= 0: wrong node order' % m.group(1))
        print('gmsh min Jacobian determinant', m.group(1))

    resaved = os.path.join(work, 'resaved.msh')
    run([gmsh, path, '-0', '-format', 'msh22', '-o', resaved], work)
    with open(resaved) as f:
        lines = f.read().split('\n')
    nodes = int(lines[lines.index('$Nodes') + 1])
    start = lines.index('$Elements')
    count = int(lines[start + 1])
    hexes, quads, surf_tags, vol_tags = 0, 0, set(), set()
    for line in lines[start + 2:start + 2 + count]:
        v = [int(x) for x in line.split()]
        etype, ntags = v[1], v[2]
        phys = v[3] if ntags else 0
        if etype == 5:
            hexes += 1
            vol_tags.add(phys)
        elif etype == 3:
            quads += 1
            surf_tags.add(phys)
    if nodes != nnodes:
        fail('expected %d nodes, gmsh read %d' % (nnodes, nodes))
    if hexes != nhexes or quads != nquads:
        fail('expected %d hexes and %d quads, gmsh read %d and %d' % (nhexes, nquads, hexes, quads))
    if len(surf_tags) != npatches or 0 in surf_tags or len(vol_tags) != 1 or 0 in vol_tags:
        fail('expected %d physical surfaces and 1 physical volume, got %s and %s'
             % (npatches, sorted(surf_tags), sorted(vol_tags)))
    print('ok')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
