# Independent check: the same voxels (a .npy written by rockvox convert, [z][y][x], 0 pore) in lbmpy,
# D3Q19 TRT (magic 3/16), Guo body force along x, halfway bounce-back (NoSlip on solid cells),
# periodic box. Prints k in lattice units, nu <u_x> / F with <> over the whole box (solid is 0).
# The flux is taken from the populations (post-collision, Guo: sum f* e = rho u + F/2), not from
# lbmpy's velocity output field, which with this set-up reads u + F (a slit between halfway walls
# showed it: its k exceeded the exact discrete Poiseuille value by nu·F/F per fluid node, linearly in tau).
import sys, time, json, numpy as np
from lbmpy import LBMConfig, Stencil, Method, ForceModel
from lbmpy.lbstep import LatticeBoltzmannStep
from lbmpy.boundaries import NoSlip

a = np.load(sys.argv[1])
tau = float(sys.argv[2]) if len(sys.argv) > 2 else 1.5
tol = float(sys.argv[3]) if len(sys.argv) > 3 else 1e-8
solid = a.transpose(2, 1, 0) != 0
n = solid.shape
omega = 1.0 / tau
nu = (tau - 0.5) / 3.0
F = 1e-6
# Even rate from the viscosity, odd rate from the magic parameter Λ = (1/ω⁺ − ½)(1/ω⁻ − ½) = 3/16,
# which puts a halfway bounce-back wall exactly halfway for any viscosity (as rockvox's TRT).
omega_odd = 1.0 / (0.5 + (3.0 / 16.0) / (tau - 0.5))
cfg = LBMConfig(stencil=Stencil.D3Q19, method=Method.TRT, relaxation_rates=[omega, omega_odd], force_model=ForceModel.GUO, force=(F, 0.0, 0.0))
step = LatticeBoltzmannStep(domain_size=n, periodicity=(True, True, True), lbm_config=cfg, compute_velocity_in_every_step=True)
def mask(x, y, z):
    i = np.floor(x).astype(int) % n[0]
    j = np.floor(y).astype(int) % n[1]
    k = np.floor(z).astype(int) % n[2]
    return solid[i, j, k]
step.boundary_handling.set_boundary(NoSlip(), mask_callback=mask)
dh = step.data_handling
pdf_name = step._pdf_arr_name
ex = np.array([d[0] for d in step.method.stencil], dtype=float)
def flux_x():
    f = dh.gather_array(pdf_name, ghost_layers=False)
    m = (f * ex).sum(axis=-1) - 0.5 * F
    m[solid] = 0.0
    return m.sum() / solid.size
t0 = time.time()
last, steps = None, 0
while True:
    step.run(100)
    steps += 100
    k = nu * flux_x() / F
    if last is not None and abs(k - last) < tol * abs(k):
        break
    last = k
    if steps > 200000:
        break
print(json.dumps({"k_lattice": k, "steps": steps, "seconds": time.time() - t0, "tau": tau, "cells": int(np.prod(n)), "fluid": int((~solid).sum())}))
