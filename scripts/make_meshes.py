#!/usr/bin/env python3
"""Writes the Gmsh (MSH 2.2 ASCII) meshes of meshes/ for the isostatic pressing scenes.

usage: make_meshes.py [output_folder]   (default: meshes/ next to this script's folder)

All parts are given as symmetric pieces: the axisymmetric meshes are r-z half sections
(x = r, y = z, z = 0 the mid-plane), the 3D meshes octants (x = 0, y = 0, z = 0 symmetry
planes). The solver recognises the symmetry planes by position, so the files carry cells only.
Sizes in mm: D = 10, H = 10; hole diameter 4; step: narrow part diameter 6, height 4.
"""
import math
import os
import sys


class Mesh:
    def __init__(self):
        self.nodes = {}
        self.order = []
        self.cells = []

    def node(self, x, y, z=0.0):
        key = (round(x, 10), round(y, 10), round(z, 10))
        if key not in self.nodes:
            self.nodes[key] = len(self.order) + 1
            self.order.append(key)
        return self.nodes[key]

    def write(self, path, cell_type):
        with open(path, "w") as f:
            f.write("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n%d\n" % len(self.order))
            for i, (x, y, z) in enumerate(self.order, 1):
                f.write("%d %.12g %.12g %.12g\n" % (i, x, y, z))
            f.write("$EndNodes\n$Elements\n%d\n" % len(self.cells))
            for i, c in enumerate(self.cells, 1):
                f.write("%d %d 2 1 1 %s\n" % (i, cell_type, " ".join(map(str, c))))
            f.write("$EndElements\n")


def ccw(pts):
    a = 0.0
    for i in range(4):
        x1, y1 = pts[i]
        x2, y2 = pts[(i + 1) % 4]
        a += x1 * y2 - x2 * y1
    return pts if a > 0 else pts[::-1]


def quads_2d(points_fn, ni, nj):
    """Quads of a structured block: points_fn(i, j) -> (x, y)."""
    out = []
    for i in range(ni):
        for j in range(nj):
            out.append(ccw([points_fn(i, j), points_fn(i + 1, j), points_fn(i + 1, j + 1), points_fn(i, j + 1)]))
    return out


def axi(path, quads):
    m = Mesh()
    for q in quads:
        m.cells.append([m.node(x, y) for x, y in q])
    m.write(path, 3)
    return m


def extrude(path, quads, h, nz):
    m = Mesh()
    for q in quads:
        for k in range(nz):
            z0, z1 = h * k / nz, h * (k + 1) / nz
            m.cells.append([m.node(x, y, z0) for x, y in q] + [m.node(x, y, z1) for x, y in q])
    m.write(path, 5)
    return m


def rect(x0, x1, y0, y1, nx, ny):
    return quads_2d(lambda i, j: (x0 + (x1 - x0) * i / nx, y0 + (y1 - y0) * j / ny), nx, ny)


def quarter_disk(R, n, m):
    """O-grid of the quarter disk: a centre square of side R/2 and two curved blocks."""
    a = 0.5 * R
    sq = rect(0, a, 0, a, n, n)

    def blk(i, j):  # square edge x = a to the arc, j along the edge, i outwards
        t = i / m
        sx, sy = a, a * j / n
        th = 0.25 * math.pi * j / n
        cx, cy = R * math.cos(th), R * math.sin(th)
        return ((1 - t) * sx + t * cx, (1 - t) * sy + t * cy)

    A = quads_2d(blk, m, n)
    B = [ccw([(y, x) for x, y in q]) for q in A]
    return sq + A + B


def quarter_annulus(ri, ro, nr, nt):
    def p(i, j):
        r = ri + (ro - ri) * i / nr
        th = 0.5 * math.pi * j / nt
        return (r * math.cos(th), r * math.sin(th))

    return quads_2d(p, nr, nt)


def main(folder):
    os.makedirs(folder, exist_ok=True)
    R, Hh = 5.0, 5.0
    made = {}
    made["cylinder_axi.msh"] = axi(os.path.join(folder, "cylinder_axi.msh"), rect(0, R, 0, Hh, 4, 4))
    made["hollow_axi.msh"] = axi(os.path.join(folder, "hollow_axi.msh"), rect(2.0, R, 0, Hh, 3, 5))
    # stepped: wide part z in [0, 3] (diameter 10), narrow part z in [3, 5] (diameter 6)
    st = [q for q in rect(0, R, 0, Hh, 5, 5) if not (min(x for x, _ in q) >= 3.0 - 1e-12 and min(y for _, y in q) >= 3.0 - 1e-12)]
    made["stepped_axi.msh"] = axi(os.path.join(folder, "stepped_axi.msh"), st)
    made["cylinder_3d.msh"] = extrude(os.path.join(folder, "cylinder_3d.msh"), quarter_disk(R, 2, 2), Hh, 3)
    made["hollow_3d.msh"] = extrude(os.path.join(folder, "hollow_3d.msh"), quarter_annulus(2.0, R, 2, 4), Hh, 3)
    for name, m in made.items():
        print("%-18s %4d nodes %4d cells" % (name, len(m.order), len(m.cells)))


if __name__ == "__main__":
    here = os.path.dirname(os.path.abspath(__file__))
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "..", "meshes"))
