#!/usr/bin/env bash
# The DEM peer comparison of docs/dem.md: one seated pack snapshot (`rockvox pack`'s sphere CSV)
# compressed between its walls at a constant wall speed, in rockvox (examples/dem_peer_compress.rs)
# and in LIGGGHTS (Debian's `liggghts`, installed here if missing) with the same contact law
# (Hertz–Mindlin, history shear spring), materials, restitution, time step and wall speed. Prints
# the wall stress of both against closure, and the time each took.
#   bash scripts/dem_peer.sh SNAPSHOT.csv [CLOSURE_MM=0.5] [STEPS=200000] [RESTITUTION=0.3]
set -euo pipefail
cd "$(dirname "$0")/.."
snap=$(realpath "$1")
closure=${2:-0.5}
steps=${3:-200000}
e=${4:-0.3}
command -v liggghts >/dev/null 2>&1 || { apt-get install -y -q liggghts >/dev/null || sudo apt-get install -y -q liggghts >/dev/null; }
cargo build -q --release --example dem_peer_compress
work=$(mktemp -d)
start=$(date +%s.%N)
./target/release/examples/dem_peer_compress "$snap" "$closure" "$steps" "$e" > "$work/rockvox.csv" 2> "$work/rockvox.err"
rv_s=$(echo "$(date +%s.%N) - $start" | bc)
dt=$(grep -oE 'dt [0-9.e+-]+' "$work/rockvox.err" | cut -d' ' -f2)
v=$(grep -oE 'wall speed [0-9.e+-]+' "$work/rockvox.err" | cut -d' ' -f3)
# The same grains, box and wall planes for LIGGGHTS: a data file and two STL squares.
python3 - "$snap" "$work" <<'EOF'
import sys
snap, work = sys.argv[1], sys.argv[2]
lines = open(snap).read().split("\n")
lx, ly, h = [float(v) * 1e-3 for v in lines[0].split()[2:5]]
rows = [[float(v) * 1e-3 for v in l.split(",")[:4]] for l in lines[2:] if l.strip()]
with open(f"{work}/pack.data", "w") as f:
    f.write(f"rockvox snapshot\n\n{len(rows)} atoms\n2 atom types\n\n0 {lx!r} xlo xhi\n0 {ly!r} ylo yhi\n-0.0005 {h + 0.0005!r} zlo zhi\n\nAtoms\n\n")
    for i, (x, y, z, r) in enumerate(rows):
        f.write(f"{i + 1} 1 {2 * r!r} 3200 {x % lx!r} {y % ly!r} {z!r}\n")
eps = 1e-9
for name, z, up in (("top", h, False), ("bottom", 0.0, True)):
    a, b, c, d = (eps, eps, z), (lx - eps, eps, z), (lx - eps, ly - eps, z), (eps, ly - eps, z)
    tris = [(a, b, c), (a, c, d)] if up else [(a, c, b), (a, d, c)]
    s = f"solid {name}\n"
    for t in tris:
        s += f" facet normal 0 0 {1 if up else -1}\n  outer loop\n" + "".join(f"   vertex {p[0]!r} {p[1]!r} {p[2]!r}\n" for p in t) + "  endloop\n endfacet\n"
    open(f"{work}/{name}.stl", "w").write(s + f"endsolid {name}\n")

EOF
cat > "$work/in.compress" <<'EOF'
atom_style granular
atom_modify map array
boundary p p f
newton off
communicate single vel yes
units si
hard_particles yes
read_data pack.data
neighbor 8.5e-5 bin
neigh_modify delay 0
# Ceramic grains (type 1) and rock walls (type 2), as rockvox's named materials.
fix m1 all property/global youngsModulus peratomtype 100e9 20e9
fix m2 all property/global poissonsRatio peratomtype 0.25 0.25
fix m3 all property/global coefficientRestitution peratomtypepair 2 ${e} ${e} ${e} ${e}
fix m4 all property/global coefficientFriction peratomtypepair 2 0.4 0.4 0.4 0.5
pair_style gran model hertz tangential history
pair_coeff * *
timestep ${dt}
fix top all mesh/surface/stress file top.stl type 2
fix bottom all mesh/surface/stress file bottom.stl type 2
fix walls all wall/gran model hertz tangential history mesh n_meshes 2 meshes top bottom
fix mv all move/mesh mesh top linear 0. 0. -${v}
fix integr all nve/sphere
variable ft equal f_top[3]
variable fb equal f_bottom[3]
thermo_style custom step atoms v_ft v_fb
thermo ${every}
thermo_modify lost ignore norm no
run ${steps}
EOF
every=$((steps / 10))
start=$(date +%s.%N)
(cd "$work" && liggghts -in in.compress -var e "$e" -var dt "$dt" -var v "$v" -var every "$every" -var steps "$steps" -echo none -log none > liggghts.out)
lg_s=$(echo "$(date +%s.%N) - $start" | bc)
area=$(python3 -c "l=open('$snap').readline().split(); print(float(l[2])*float(l[3])*1e-6)")
echo "closure_mm,rockvox_psi,liggghts_psi,ratio"
python3 - "$work" "$every" "$area" <<'EOF'
import sys, csv
work, every, area = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
rv = {int(r["step"]): r for r in csv.DictReader(open(f"{work}/rockvox.csv"))}
on = False
for l in open(f"{work}/liggghts.out"):
    t = l.split()
    if t[:2] == ["Step", "Atoms"]:
        on = True
        continue
    if on and len(t) == 4 and t[0].isdigit():
        s = int(t[0])
        if s > 0 and s % every == 0 and s in rv:
            lg = float(t[2]) / area / 6894.757293168
            r = float(rv[s]["stress_top_psi"])
            print(f"{float(rv[s]['closure_mm']):.3f},{r:.1f},{lg:.1f},{r / lg:.4f}")
    elif on and not (t and t[0].isdigit()):
        on = False
EOF
echo "rockvox ${rv_s} s, LIGGGHTS (one process) ${lg_s} s, $steps steps"
rm -rf "$work"
