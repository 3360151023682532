#!/usr/bin/env bash
# Fuzz every file reader and the scene parser with libFuzzer (cargo-fuzz, nightly): SECONDS
# seconds per target (default 600), one target after another. Seeds come from the test
# fixtures. A crash, hang (10 s) or allocation past 2 GiB stops a target and leaves its input
# in fuzz/artifacts/TARGET/; copy it to tests/fixtures/fuzz/TARGET/ once fixed, where
# tests/fuzz_regressions.rs reads it on stable. Prints the executions per target (docs/reliability.md
# keeps the last counts).
#   bash scripts/fuzz.sh [SECONDS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-600}
shift || true
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(tiff npy metaimage hdf5 sphere_csv scene)
command -v cargo-fuzz >/dev/null 2>&1 || cargo install cargo-fuzz
# A huge allocation returns null as it does outside the sanitizer, where libhdf5 then reports
# an error: the readers are judged by what a real run would do.
export ASAN_OPTIONS=${ASAN_OPTIONS:-allocator_may_return_null=1}
seed() {
  local t=$1 c=fuzz/corpus/$1
  mkdir -p "$c"
  case $t in
    tiff) cp tests/fixtures/*.tif tests/fixtures/bad/truncated_tiff/*.tif "$c"/ ;;
    npy) cp tests/fixtures/*.npy tests/fixtures/bad/*/*.npy "$c"/ ;;
    hdf5) cp tests/fixtures/volume.h5 "$c"/ ;;
    metaimage) for m in tests/fixtures/bad/*/*.mhd; do cat "$m" > "$c/$(basename "$m")"; printf '\0' >> "$c/$(basename "$m")"; head -c 64 /dev/zero >> "$c/$(basename "$m")"; done ;;
    sphere_csv) printf '# box_mm 2 2 1 periodic 1 1 0\nx_mm,y_mm,z_mm,r_mm,material\n1,1,0.5,0.2,ceramic\n1.5,1,0.5,0.2,sand\n' > "$c/two.csv" ;;
    scene) cp data-synthetic/scenes/*.toml tests/fixtures/bad/unknown_scene_key/scene.toml "$c"/; cargo run -q --release --bin rockvox -- run --print-default > "$c/default.toml" ;;
  esac
  if [ -d "tests/fixtures/fuzz/$t" ]; then cp "tests/fixtures/fuzz/$t"/* "$c"/; fi
}
for t in "${targets[@]}"; do
  seed "$t"
  log=fuzz/$t.log
  cargo +nightly fuzz run "$t" "fuzz/corpus/$t" -- -max_total_time="$secs" -timeout=10 -rss_limit_mb=4096 -malloc_limit_mb=2048 -print_final_stats=1 >"$log" 2>&1 || { echo "$t: FOUND A PROBLEM, see $log and fuzz/artifacts/$t/"; }
  execs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' || echo "?")
  echo "$t: $execs executions in $secs s, corpus $(ls "fuzz/corpus/$t" | wc -l) inputs"
done
