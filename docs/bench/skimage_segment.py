"""scikit-image / SciPy timings for the segmentation steps (median, Otsu, multi-Otsu, labelling)
on a 3-D uint16 volume (z, y, x) saved as .npy, one operation per process so that each peak RSS
is its own. Usage (scratch venv outside the repo):

    python3 -m venv /tmp/skvenv && /tmp/skvenv/bin/pip install "scikit-image>=0.26,<0.27" "scipy>=1.17,<1.18"
    for op in median1 otsu multiotsu3 label6 label26 otsu_h256 multiotsu3_h256; do
        /tmp/skvenv/bin/python docs/bench/skimage_segment.py VOLUME.npy $op
    done

Operations (only the call itself is timed, after loading and any preparation):
    median1     scipy.ndimage.median_filter(a, size=3)        3x3x3 cube, mode 'reflect'
    otsu        skimage.filters.threshold_otsu(a)             (nbins=256 is ignored for uint16, see below)
    multiotsu3  skimage.filters.threshold_multiotsu(a, classes=3)
    label6      scipy.ndimage.label(a <= t, generate_binary_structure(3, 1))   6-connectivity
    label26     scipy.ndimage.label(a <= t, generate_binary_structure(3, 3))   26-connectivity
    otsu_h256       threshold_otsu(hist=...) on np.histogram(a, bins=256), histogram timed too
    multiotsu3_h256 threshold_multiotsu(hist=..., classes=3), same 256-bin histogram, timed too
For label6/label26, t = threshold_otsu(a) and the mask a <= t are computed before the timer starts.

Caveat: skimage ignores `nbins` for integer images (skimage.exposure.histogram keeps one bin per
integer value from min to max), so `otsu` and `multiotsu3` on uint16 work on up to 65536 bins, not
256. multiotsu3 then builds an nbins x nbins float32 lookup table: time and memory grow with the
square of the gray range, not with the voxel count (a 32^3 volume spanning ~46000 values took ~30 s
and 4 GiB). The *_h256 ops use 256 equal bins over [min, max], the binning rockvox uses by default.
"""
import resource
import sys
import time

import numpy as np
import scipy
import skimage
from scipy import ndimage
from skimage import filters

OPS = ("median1", "otsu", "multiotsu3", "label6", "label26", "otsu_h256", "multiotsu3_h256")


def main():
    if len(sys.argv) != 3 or sys.argv[2] not in OPS:
        raise SystemExit(f"usage: {sys.argv[0]} VOLUME.npy {{{'|'.join(OPS)}}}")
    path, op = sys.argv[1], sys.argv[2]
    a = np.load(path)
    if a.ndim != 3 or a.dtype != np.uint16:
        raise SystemExit(f"expected a 3-D uint16 array, got {a.ndim}-D {a.dtype}")
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    mask = structure = None
    if op in ("label6", "label26"):
        mask = a <= filters.threshold_otsu(a)
        structure = ndimage.generate_binary_structure(3, 1 if op == "label6" else 3)

    def hist256():
        counts, edges = np.histogram(a, bins=256)
        return counts, (edges[:-1] + edges[1:]) / 2

    t = time.perf_counter()
    if op == "median1":
        ndimage.median_filter(a, size=3)
    elif op == "otsu":
        filters.threshold_otsu(a)
    elif op == "multiotsu3":
        filters.threshold_multiotsu(a, classes=3)
    elif op == "otsu_h256":
        filters.threshold_otsu(hist=hist256())
    elif op == "multiotsu3_h256":
        filters.threshold_multiotsu(hist=hist256(), classes=3)
    else:
        ndimage.label(mask, structure=structure)
    secs = time.perf_counter() - t
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(f"skimage {skimage.__version__} scipy {scipy.__version__} {op} {a.shape}: {secs:.3f} s, peak RSS {peak / 1024:.0f} MiB (input loaded: {base / 1024:.0f} MiB)")


if __name__ == "__main__":
    main()
