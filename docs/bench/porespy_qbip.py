"""PoreSpy 3.2 `qbip` (invasion percolation) on a volume, timed and compared with rockvox.

    python porespy_qbip.py VOLUME.npy [--outlet x+] [--rockvox SEQ.npy] [--reps 2]

VOLUME.npy: 0 = pore (the Berea convention). Inlet: the x = 0 face ([z, y, x] arrays, so the
last axis). The JIT is warmed on a small image first, so the time is the run, not the compile;
the distance transform is timed apart. With --rockvox, the rockvox sequence written by
`rockvox analyze drainage VOLUME --sequence-out SEQ.npy` is compared voxel by voxel (steps made
contiguous over the steps that invade voxels, as PoreSpy does) and on the pressure-controlled
S_w(P) curves.
"""
import argparse, json, time
import numpy as np
import porespy as ps

ap = argparse.ArgumentParser()
ap.add_argument("volume")
ap.add_argument("--outlet", default=None)
ap.add_argument("--rockvox", default=None)
ap.add_argument("--reps", type=int, default=1)
a = ap.parse_args()

im = np.load(a.volume) == 0
def face(f):
    m = np.zeros_like(im)
    ax = {"x": 2, "y": 1, "z": 0}[f[0]]
    sl = [slice(None)] * 3
    sl[ax] = 0 if f[1] == "-" else -1
    m[tuple(sl)] = True
    return m

w = ps.generators.blobs(shape=[30, 30, 30], porosity=0.5, seed=1)
wi = np.zeros_like(w); wi[:, :, 0] = True
wo = np.zeros_like(w); wo[:, :, -1] = True
ps.simulations.qbip(im=w, inlets=wi, outlets=wo)

t0 = time.perf_counter()
dt = ps.tools.get_edt()(im)
t_edt = time.perf_counter() - t0
best = None
for _ in range(a.reps):
    t0 = time.perf_counter()
    r = ps.simulations.qbip(im=im, dt=dt, inlets=face("x-"), outlets=face(a.outlet) if a.outlet else None)
    t = time.perf_counter() - t0
    best = t if best is None else min(best, t)
out = {"pore_voxels": int(im.sum()), "edt_s": t_edt, "qbip_s": best, "steps": int(r.im_seq.max())}

def envelope(seq, pc, pore):
    """S_w after each pressure of the raised-pressure curve: the running maximum of each step's
    entry pressure, and the saturation when the pressure first exceeds it."""
    s = seq[pore]
    n = pore.sum()
    order = np.argsort(s[s > 0], kind="stable")
    steps = np.unique(s[s > 0])
    counts = np.bincount(s[s > 0])[steps]
    # entry pressure of each step: the pc of any voxel of that step
    first = {}
    for v, p in zip(s[s > 0], pc[pore][s > 0]):
        if v not in first:
            first[v] = p
    p_step = np.array([first[v] for v in steps])
    env = np.maximum.accumulate(p_step)
    sw = 1.0 - np.cumsum(counts) / n
    return env, sw

if a.rockvox:
    rv = np.load(a.rockvox).astype(np.int64)
    ref = r.im_seq.astype(np.int64)
    vals = np.unique(rv[rv > 0])
    remap = np.zeros(rv.max() + 1, np.int64)
    remap[vals] = np.arange(1, len(vals) + 1)
    rvc = np.where(rv > 0, remap[np.clip(rv, 0, None)], np.where(rv < 0, -1, 0))
    out["voxels_same_step"] = float((rvc[im] == ref[im]).mean())
    out["steps_rockvox"] = int(rvc.max())
    # The curves: S_w at every pressure of either curve.
    pc = r.im_pc
    e_ref, s_ref = envelope(ref, pc, im)
    e_rv, s_rv = envelope(rvc, pc, im)
    grid = np.unique(np.concatenate([e_ref, e_rv]))
    at = lambda e, s, p: np.where(np.searchsorted(e, p, side="right") > 0, s[np.clip(np.searchsorted(e, p, side="right") - 1, 0, None)], 1.0)
    out["max_sw_difference_on_curve"] = float(np.max(np.abs(at(e_ref, s_ref, grid) - at(e_rv, s_rv, grid))))
print(json.dumps(out))
