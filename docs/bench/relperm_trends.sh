#!/usr/bin/env bash
# The seed's chapter-6 trends on a sphere pack (docs/relperm.md, "Trends"): k_rw and k_rn
# against S_w, at three contact angles and at two capillary numbers. The pack: overlapping
# spheres 48³, grain radius 6 voxels, φ 0.36, seed 3, drained from x = 0 by invasion; M = 1;
# each point runs to the extrapolated steady test (tolerance 1e-3) or 20 000 steps.
# Usage: docs/bench/relperm_trends.sh OUTDIR [ROCKVOX]
set -euo pipefail
out=${1:?usage: relperm_trends.sh OUTDIR [ROCKVOX]}
rv=${2:-target/release/rockvox}
mkdir -p "$out"
"$rv" generate overlapping-spheres --size 48,48,48 --radius 6 --porosity 0.36 --seed 3 --voxel-size 5um -o "$out/pack48.tif"
common=(--sw 0.75,0.5,0.3 --viscosity-ratio 1 --max-steps 20000 --tol 1e-3 --precision f32)
for theta in 20 45 70; do
  "$rv" sim relperm "$out/pack48.tif" "${common[@]}" --contact-angle "$theta" --force 2e-5 --json -o "$out/theta$theta" > "$out/theta$theta.json"
done
for force in 1e-5 4e-5; do
  "$rv" sim relperm "$out/pack48.tif" "${common[@]}" --contact-angle 45 --force "$force" --json -o "$out/force$force" > "$out/force$force.json"
done
python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
print("| case | S_w | k_rw | k_rn | Ca | steps | steady |\n|---|---|---|---|---|---|---|")
# theta45 is also the force 2e-5 case of the capillary-number row.
for name in ["theta20", "theta45", "theta70", "force1e-5", "force4e-5"]:
    d = json.load(open(f"{out}/{name}.json"))
    for p in d["points"]:
        print(f"| {name} | {p['s_w']:.3f} | {p['k_rw']:.4f} | {p['k_rn']:.4f} | {p['ca']:.2e} | {p['steps']} | {p['converged']} |")
PY
