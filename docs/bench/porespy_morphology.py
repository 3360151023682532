"""PoreSpy 3.2 timings on the volume `rockvox bench morphology --save-npy` wrote, one operation
per process so that each peak RSS is its own. Usage (scratch venv outside the repo):

    python3 -m venv /tmp/psvenv && /tmp/psvenv/bin/pip install "porespy>=3.2,<3.3"
    rockvox bench morphology --save-npy /tmp/blobs200.npy
    for op in edt lt_default lt_integer porosimetry_integer skeleton; do
        /tmp/psvenv/bin/python docs/bench/porespy_morphology.py /tmp/blobs200.npy $op
    done
"""
import resource
import sys
import time

import numpy as np
import porespy as ps


def main():
    path, op = sys.argv[1], sys.argv[2]
    im = np.load(path).astype(bool)
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    dt = ps.tools.get_edt()(im) if op != "edt" else None
    sizes = np.arange(int(dt.max()), 0, -1) if dt is not None else None
    inlets = np.zeros_like(im)
    inlets[:, :, 0] = True
    t = time.perf_counter()
    if op == "edt":
        ps.tools.get_edt()(im)
    elif op == "lt_default":
        ps.filters.local_thickness(im)
    elif op == "lt_integer":
        ps.filters.local_thickness(im, sizes=sizes)
    elif op == "porosimetry_integer":
        ps.filters.porosimetry(im, sizes=sizes, inlets=inlets)
    elif op == "skeleton":
        # PoreSpy's network tools thin with scikit-image's Lee (1994) skeletonize.
        from skimage.morphology import skeletonize
        sk = skeletonize(im)
        print(f"skeleton voxels: {int(sk.sum())}")
    else:
        raise SystemExit(f"unknown op {op}")
    secs = time.perf_counter() - t
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(f"porespy {ps.__version__} {op} {im.shape}: {secs:.3f} s, peak RSS {peak / 1024:.0f} MiB (input loaded: {base / 1024:.0f} MiB)")


if __name__ == "__main__":
    main()
