#!/usr/bin/env bash
# The seed's findings on compacted proppant packs (docs/flow.md, "The seed's findings"):
# β, the transit-time tail exponent and fines capture against the COV of the grain diameters
# and the closure stress. Each case is one scene: a DEM pack of 0.63 mm ceramic grains (normal
# diameters of the given COV) at 1 lb/ft² on 2.5 × 2.5 mm, compacted between sandstone faces to
# the stress, voxelized at 35 µm (18 voxels per mean diameter; the smallest grains of COV 0.35,
# cut at a quarter of the mean, are 4.5 voxels across), then permeability, Forchheimer, velocity and
# fines stages. Usage: docs/bench/seed_findings.sh OUTDIR [ROCKVOX]
set -euo pipefail
out=${1:?usage: seed_findings.sh OUTDIR [ROCKVOX]}
rv=${2:-target/release/rockvox}
mkdir -p "$out"
for cov in 0.05 0.2 0.35; do
  for stress in 2000 6000; do
    name="cov${cov}_${stress}psi"
    cat > "$out/$name.toml" <<TOML
title = "seed findings: COV $cov, $stress psi"
[input.proppant]
dist = "normal:0.63mm:cov=$cov"
material = "ceramic"
concentration = ["1lb/ft2"]
area = "2.5mmx2.5mm"
stress = ["${stress}psi"]
rock = "sandstone"
resolution = "0.035mm"
seed = 1
[stages.porosity]
[stages.permeability]
axis = "x"
[stages.forchheimer]
re = "0.05:20"
points = 8
tol = 1e-5
[stages.velocity]
[stages.fines]
diameters = "0.01um:10um"
count = 7
particles = 5000
TOML
    "$rv" run "$out/$name.toml" -o "$out/$name" > "$out/$name.log" 2>&1 || echo "$name failed: see $out/$name.log" >&2
  done
done
python3 - "$out" <<'PY'
import json, sys, glob, os
out = sys.argv[1]
print("| COV | stress (psi) | φ | k (D) | β (1/m) | β√k | onset Re | α (transit tail) | d_p least deposition MC (µm) | R–T (µm) | deposited at 1 µm |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
for d in sorted(glob.glob(os.path.join(out, "cov*psi"))):
    j = json.load(open(os.path.join(d, "report.json")))["stages"]
    cov, stress = os.path.basename(d)[3:].split("_")
    f, v, fi = j["forchheimer"], j["velocity"], j["fines"]["result"]
    fit = f["fit"] or {}
    one = min(fi["points"], key=lambda p: abs(p["diameter_m"] - 1e-6))
    t = v["transit_tail"] or {}
    print(f"| {cov} | {stress[:-3]} | {j['porosity']['total']:.3f} | {f['k']['darcy']:.0f} | {f['beta_per_m']:.3e} | {fit.get('beta_sqrt_k', float('nan')):.4f} | {f['onset_reynolds'] or float('nan'):.2f} | {t.get('alpha', float('nan')):.2f} ± {t.get('alpha_stderr', float('nan')):.2f} | {(fi['minimum_deposition_diameter_m'] or float('nan'))*1e6:.3f} | {(fi['minimum_correlation_diameter_m'] or float('nan'))*1e6:.3f} | {100*one['deposited_fraction']:.1f} % |")
PY
