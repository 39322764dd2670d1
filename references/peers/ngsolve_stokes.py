"""Peer timing of the Stokes MMS problem of `eulerfsi verify mms-stokes` with NGSolve + UMFPACK,
one thread, independent of eulerfsi: what `speed-vs-ngsolve` compares against.

The same discretisation as ours: Q2 velocity (NGSolve's order-2 H1 on quadrilaterals) and
discontinuous P1 pressure. NGSolve has no P1disc space on quadrilaterals (its order-1 L2 on
quads is Q1disc, four dofs per cell), so the pressure is p = p0 + p1 (x - xc)/h + p2 (y - yc)/h
with three piecewise-constant L2 fields and the cell centre (xc, yc): span{1, x, y} on every
cell, exactly P1disc, 3 dofs per cell (45,570 unknowns at level 6, as ours). Unit square with
2^L x 2^L cells, nu = 1, the manufactured solution of harness/src/suites/manufactured.rs,
Dirichlet velocity everywhere, one pressure dof fixed, the gradient form nu (grad u, grad v),
3 x 3 Gauss points (intorder 5) like ours, no static condensation, UMFPACK.

Timed per repeat, like our `assemble_s` + `solve_s`: `assemble_s` = a new BilinearForm and
LinearForm assembled (NGSolve builds its matrix graph there; ours is `setup_s`, reported
apart), `factor_solve_s` = a fresh UMFPACK factorisation and the solve. The mesh and the
spaces are made once (`setup_s`). The errors show that it is the same problem (ours at level
6: u_l2 3.55e-6, p_l2 1.19e-4).

    pip install ngsolve                 # 6.2.2608 was used
    python ngsolve_stokes.py LEVEL [REPEATS]     # prints one JSON object
"""
import json
import os
import sys
import time

# one thread everywhere, also in the BLAS under UMFPACK (set before the libraries load)
for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[var] = "1"

from ngsolve import (BND, CF, ET, L2, BilinearForm, GridFunction, Integrate, InnerProduct,
                     IntegrationRule, LinearForm, SetNumThreads, VectorH1, cos, div, dx, grad,
                     sin, x, y)
from ngsolve.meshes import MakeStructured2DMesh
import ngsolve

level = int(sys.argv[1])
repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 3
SetNumThreads(1)
n = 2 ** level
h = 1.0 / n
pi = 3.141592653589793

t0 = time.perf_counter()
mesh = MakeStructured2DMesh(quads=True, nx=n, ny=n)
V = VectorH1(mesh, order=2, dirichlet=".*")
P0 = L2(mesh, order=0)
X = V * P0 * P0 * P0
xc, yc = GridFunction(P0), GridFunction(P0)
xc.Set(x)
yc.Set(y)
(u, p0, p1, p2), (v, q0, q1, q2) = X.TnT()
sx, sy = (x - xc) / h, (y - yc) / h
p = p0 + p1 * sx + p2 * sy
q = q0 + q1 * sx + q2 * sy
free = X.FreeDofs()
free.Clear(X.Range(1).start)  # one pressure dof fixed, as ours

# the manufactured solution (harness/src/suites/manufactured.rs): u = curl(X(x) Y(y))
A, B, C = 1.3 * pi, 0.2, 0.5
Xf = [sin(A * x + B) + C * x**3, A * cos(A * x + B) + 3 * C * x**2,
      -A * A * sin(A * x + B) + 6 * C * x, -A**3 * cos(A * x + B) + 6 * C]
Yf = [cos(pi * y) + 0.5 * y**2, -pi * sin(pi * y) + y, -pi * pi * cos(pi * y) + 1,
      pi**3 * sin(pi * y)]
u_exact = CF((Xf[0] * Yf[1], -Xf[1] * Yf[0]))
p_exact = sin(pi * x) * cos(pi * y)
lap = CF((Xf[2] * Yf[1] + Xf[0] * Yf[3], -(Xf[3] * Yf[0] + Xf[1] * Yf[2])))
grad_p = CF((pi * cos(pi * x) * cos(pi * y), -pi * sin(pi * x) * sin(pi * y)))
nu = 1.0
f = -nu * lap + grad_p
setup_s = time.perf_counter() - t0

quad = dx(intrules={ET.QUAD: IntegrationRule(ET.QUAD, 5)})  # 3 x 3 Gauss points per cell
samples = []
for _ in range(max(repeats, 1)):
    t = time.perf_counter()
    a = BilinearForm(X)
    a += (nu * InnerProduct(grad(u), grad(v)) - div(v) * p - div(u) * q) * quad
    a.Assemble()
    rhs = LinearForm(X)
    rhs += f * v * quad
    rhs.Assemble()
    assemble_s = time.perf_counter() - t

    gfu = GridFunction(X)
    gfu.components[0].Set(u_exact, BND)
    t = time.perf_counter()
    inv = a.mat.Inverse(free, inverse="umfpack")
    res = rhs.vec.CreateVector()
    res.data = rhs.vec - a.mat * gfu.vec
    gfu.vec.data += inv * res
    factor_solve_s = time.perf_counter() - t
    samples.append((assemble_s, factor_solve_s))
    del inv

uh = gfu.components[0]
ph = gfu.components[1] + gfu.components[2] * sx + gfu.components[3] * sy
mean = Integrate(ph, mesh)
u_l2 = Integrate(InnerProduct(uh - u_exact, uh - u_exact), mesh, order=10) ** 0.5
p_l2 = Integrate((ph - mean - p_exact) ** 2, mesh, order=10) ** 0.5


def median(v):
    s = sorted(v)
    m = len(s) // 2
    return s[m] if len(s) % 2 else 0.5 * (s[m - 1] + s[m])


print(json.dumps({
    "peer": f"NGSolve {ngsolve.__version__} + UMFPACK, one thread",
    "level": level,
    "ndof": X.ndof,
    "setup_s": setup_s,
    "assemble_s": median([s[0] for s in samples]),
    "factor_solve_s": median([s[1] for s in samples]),
    "assemble_s_samples": [s[0] for s in samples],
    "factor_solve_s_samples": [s[1] for s in samples],
    "u_l2": u_l2,
    "p_l2": p_l2,
}))
