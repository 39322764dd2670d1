#!/usr/bin/env python3
"""Writes the Gmsh test meshes of this directory with Gmsh itself (the `gmsh` package on
PyPI, tested with 4.15.2: `pip install gmsh`, then `python3 generate.py` here).

The tests read these files; they do not need Gmsh. Re-running the script rewrites them.

holed_rectangle_r{R}_o{O}_v{V}_{ascii|binary}.msh
    [0, 2] x [0, 1] with a hole of radius 0.2 centred at (1, 0.5): exact area
    2 - 0.04 pi = 1.874336. Structured quadrilaterals (an O-grid of four transfinite ring
    blocks around the hole inside the box [0.5, 1.5] x [0, 1], and one block on each side),
    3 * 2^R cells on each quarter of the hole, so that R + 1 halves every cell of R.
    Element order O (1: 4-node quads and 2-node lines; 2: 9-node quads, type 10, and 3-node
    lines, type 8, whose edge nodes Gmsh places on the circle), format version V (2.2 or
    4.1), ASCII or binary. Physical curves "cylinder", "wall" (y = 0 and y = 1), "inflow"
    (x = 0) and "outflow" (x = 2), physical surface "fluid".

dfg_channel_o{O}_v4.1_ascii.msh
    The DFG "flow around a cylinder" channel (Schaefer & Turek 1996): [0, 2.2] x [0, 0.41],
    cylinder of radius 0.05 centred at (0.2, 0.2). An O-grid of 16 cells in two radial
    layers (graded 1.5) inside the box [0.1, 0.3]^2, a 3 x 3 block layout around it, 12
    columns graded 1.2 downstream: 160 cells, like the built-in coarse mesh but made
    independently (uniform box sides, Gmsh's transfinite node placement). Physical curves
    "inflow", "outflow", "wall", "cylinder".
"""

import math
import os

import gmsh

HERE = os.path.dirname(os.path.abspath(__file__))


def transfinite(curves, n, progression=1.0):
    for c in curves:
        gmsh.model.geo.mesh.setTransfiniteCurve(abs(c), n + 1, "Progression", progression)


def surface(loop_curves):
    loop = gmsh.model.geo.addCurveLoop(loop_curves)
    s = gmsh.model.geo.addPlaneSurface([loop])
    gmsh.model.geo.mesh.setTransfiniteSurface(s)
    gmsh.model.geo.mesh.setRecombine(2, s)
    return s


def o_grid(cx, cy, r, box, per_quarter, layers, grading):
    """Ring blocks between the circle (cx, cy, r) and the box (x0, y0, x1, y1), whose
    corners lie on the diagonals through the centre. Returns (surfaces, arcs, box sides
    bottom/right/top/left as curve tags from corner to corner counter-clockwise, corner
    point tags)."""
    x0, y0, x1, y1 = box
    geo = gmsh.model.geo
    centre = geo.addPoint(cx, cy, 0)
    corners = [(x1, y0), (x1, y1), (x0, y1), (x0, y0)]  # lower right, ccw
    box_pts = [geo.addPoint(x, y, 0) for x, y in corners]
    circ_pts = []
    for x, y in corners:
        a = math.atan2(y - cy, x - cx)
        circ_pts.append(geo.addPoint(cx + r * math.cos(a), cy + r * math.sin(a), 0))
    arcs = [geo.addCircleArc(circ_pts[k], centre, circ_pts[(k + 1) % 4]) for k in range(4)]
    sides = [geo.addLine(box_pts[k], box_pts[(k + 1) % 4]) for k in range(4)]
    rays = [geo.addLine(circ_pts[k], box_pts[k]) for k in range(4)]
    transfinite(arcs + sides, per_quarter)
    transfinite(rays, layers, grading)
    surfaces = []
    for k in range(4):
        k1 = (k + 1) % 4
        surfaces.append(surface([rays[k], sides[k], -rays[k1], -arcs[k]]))
    return surfaces, arcs, sides, box_pts


def holed_rectangle(level, order, version, binary, path):
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("holed_rectangle")
    geo = gmsh.model.geo
    n = 3 * 2**level
    ring, arcs, sides, box = o_grid(1.0, 0.5, 0.2, (0.5, 0.0, 1.5, 1.0), n, 2 * 2**level, 1.0)
    # box corners: box[0] = (1.5, 0), box[1] = (1.5, 1), box[2] = (0.5, 1), box[3] = (0.5, 0);
    # sides[k] runs from box[k] to box[k + 1]: right, top, left, bottom
    p00, p20, p21, p01 = (geo.addPoint(x, y, 0) for x, y in [(0, 0), (2, 0), (2, 1), (0, 1)])
    cols = 2 * 2**level
    # left block [0, 0.5] x [0, 1]
    lb, lt, ll = geo.addLine(p00, box[3]), geo.addLine(box[2], p01), geo.addLine(p01, p00)
    transfinite([lb, lt], cols)
    transfinite([ll], n)
    left = surface([lb, -sides[2], lt, ll])
    # right block [1.5, 2] x [0, 1]
    rb, rr, rt = geo.addLine(box[0], p20), geo.addLine(p20, p21), geo.addLine(p21, box[1])
    transfinite([rb, rt], cols)
    transfinite([rr], n)
    right = surface([rb, rr, rt, -sides[0]])
    geo.synchronize()
    gmsh.model.addPhysicalGroup(1, arcs, name="cylinder")
    gmsh.model.addPhysicalGroup(1, [lb, sides[3], rb, lt, sides[1], rt], name="wall")
    gmsh.model.addPhysicalGroup(1, [ll], name="inflow")
    gmsh.model.addPhysicalGroup(1, [rr], name="outflow")
    gmsh.model.addPhysicalGroup(2, ring + [left, right], name="fluid")
    write(order, version, binary, path)


def dfg_channel(order, path):
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("dfg_channel")
    geo = gmsh.model.geo
    ring, arcs, sides, box = o_grid(0.2, 0.2, 0.05, (0.1, 0.1, 0.3, 0.3), 4, 2, 1.5)
    xs, ys = [0.0, 0.1, 0.3, 2.2], [0.0, 0.1, 0.3, 0.41]
    ncols, nrows = [2, 4, 12], [2, 4, 2]
    progression = [1.0, 1.0, 1.2]
    pts = {}
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            if (i, j) == (2, 1):
                pts[i, j] = box[0]
            elif (i, j) == (2, 2):
                pts[i, j] = box[1]
            elif (i, j) == (1, 2):
                pts[i, j] = box[2]
            elif (i, j) == (1, 1):
                pts[i, j] = box[3]
            else:
                pts[i, j] = geo.addPoint(x, y, 0)
    box_side = {((2, 1), (2, 2)): sides[0], ((1, 2), (2, 2)): -sides[1],
                ((1, 1), (1, 2)): -sides[2], ((1, 1), (2, 1)): sides[3]}
    # box sides run ccw from the lower right corner: right, top (right to left), left
    # (top to bottom), bottom; box_side maps (from, to) in increasing grid order to a
    # signed curve tag
    lines = {}

    def line(a, b, count, prog=1.0):
        key = (a, b)
        if key in box_side:
            return box_side[key]
        if key not in lines:
            lines[key] = geo.addLine(pts[a], pts[b])
            transfinite([lines[key]], count, prog)
        return lines[key]

    blocks, walls, inflow, outflow = [], [], [], []
    for i in range(3):
        for j in range(3):
            if (i, j) == (1, 1):
                continue
            bottom = line((i, j), (i + 1, j), ncols[i], progression[i])
            top = line((i, j + 1), (i + 1, j + 1), ncols[i], progression[i])
            left = line((i, j), (i, j + 1), nrows[j])
            right = line((i + 1, j), (i + 1, j + 1), nrows[j])
            blocks.append(surface([bottom, right, -top, -left]))
            if j == 0:
                walls.append(bottom)
            if j == 2:
                walls.append(top)
            if i == 0:
                inflow.append(left)
            if i == 2:
                outflow.append(right)
    geo.synchronize()
    gmsh.model.addPhysicalGroup(1, inflow, name="inflow")
    gmsh.model.addPhysicalGroup(1, outflow, name="outflow")
    gmsh.model.addPhysicalGroup(1, [abs(w) for w in walls], name="wall")
    gmsh.model.addPhysicalGroup(1, arcs, name="cylinder")
    gmsh.model.addPhysicalGroup(2, ring + blocks, name="fluid")
    write(order, 4.1, False, path)


def write(order, version, binary, path):
    gmsh.model.mesh.generate(2)
    if order == 2:
        # complete (9-node) quadrangles, edge nodes on the geometry
        gmsh.option.setNumber("Mesh.SecondOrderIncomplete", 0)
        gmsh.model.mesh.setOrder(2)
    gmsh.option.setNumber("Mesh.MshFileVersion", version)
    gmsh.option.setNumber("Mesh.Binary", 1 if binary else 0)
    gmsh.write(path)
    gmsh.finalize()


def main():
    for level in range(3):
        for order in (1, 2):
            for version in (2.2, 4.1):
                for binary in (False, True):
                    name = "holed_rectangle_r{}_o{}_v{}_{}.msh".format(
                        level, order, version, "binary" if binary else "ascii")
                    holed_rectangle(level, order, version, binary, os.path.join(HERE, name))
    for order in (1, 2):
        dfg_channel(order, os.path.join(HERE, "dfg_channel_o{}_v4.1_ascii.msh".format(order)))


if __name__ == "__main__":
    main()
