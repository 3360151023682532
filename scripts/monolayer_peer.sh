#!/bin/bash
# The square monolayer of docs/conductivity.md (equal spheres D = 0.6 mm at pitch 0.75 mm, plates
# tangent) at 16, 24 and 36 voxels per diameter, in rockvox and in lbmpy on the same voxels
# (halfway bounce-back, TRT with magic 3/16, body force along x), one right after the other.
# Needs a venv with lbmpy: python3 -m venv /tmp/lbvenv && /tmp/lbvenv/bin/pip install lbmpy numpy
# Usage: bash scripts/monolayer_peer.sh [PYTHON] (default /tmp/lbvenv/bin/python)
set -euo pipefail
py=${1:-/tmp/lbvenv/bin/python}
here=$(cd "$(dirname "$0")/.." && pwd)
rv=${ROCKVOX:-$here/target/release/rockvox}
w=$(mktemp -d)
trap 'rm -rf "$w"' EXIT
printf '# box_mm 0.75 0.75 0.6 periodic 1 1 0\nx_mm,y_mm,z_mm,r_mm,material\n0.375,0.375,0.3,0.3,ceramic\n' > "$w/s.csv"
echo "| D/Δx | voxel µm | nz | rockvox k (lattice) | lbmpy k (lattice) | ratio | C rockvox (m³) | rockvox s | lbmpy s |"
echo "|---|---|---|---|---|---|---|---|---|"
for n in 16 24 36; do
  v=$(python3 -c "print(600/$n)")
  "$rv" generate dem-pack "$w/s.csv" --voxel-size "${v}um" -o "$w/m$n.tif" > /dev/null
  "$rv" convert "$w/m$n.tif" "$w/m$n.npy" > /dev/null
  t0=$(date +%s.%N)
  "$rv" sim perm "$w/m$n.tif" --axis x --precision f64 --tau 1.5 --tol 1e-10 --convergence plain -o "$w/p$n" --json > "$w/r$n.json" 2>/dev/null
  t1=$(date +%s.%N)
  "$py" "$here/scripts/monolayer_lbmpy.py" "$w/m$n.npy" 1.5 1e-10 > "$w/l$n.json" 2>/dev/null
  t2=$(date +%s.%N)
  python3 - "$w/r$n.json" "$w/l$n.json" "$n" "$v" "$t0" "$t1" "$t2" <<'PY'
import json, sys
r = json.load(open(sys.argv[1])); l = json.load(open(sys.argv[2]))
n, v = int(sys.argv[3]), float(sys.argv[4]) * 1e-6
t0, t1, t2 = map(float, sys.argv[5:8])
kr = r["permeability"]["axes"][0]["k"]["lattice"]; kl = l["k_lattice"]
nz = n + 2
print(f"| {n} | {v*1e6:.3f} | {nz} | {kr:.7f} | {kl:.7f} | {kl/kr:.7f} | {kr*v**3*nz:.5e} | {t1-t0:.1f} | {t2-t1:.1f} |")
PY
done
