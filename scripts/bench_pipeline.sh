#!/usr/bin/env bash
# Benchmark of `aggfab run` on the embedded default scene (issue 6: under 2 minutes at fast on a
# 2-core machine). Cold run (empty output directory), then a warm rerun (everything reused), then
# a rerun after changing only the design load (verdict + report rerun). Prints one line per run:
#   case, wall s, peak RSS MiB, stages run.
# Usage: scripts/bench_pipeline.sh [fidelity]   (default fast)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin="$PWD/target/release/aggfab"
default_scene="$PWD/profiles/scenes/study-tetrahedron.toml"
fid="${1:-fast}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$work"
measure() {
  local name="$1"; shift
  /usr/bin/time -f "%e %M" -o time.txt "$bin" "$@" > out.json 2> err.txt || { cat err.txt; exit 1; }
  read -r wall rss < time.txt
  stages=$(python3 -c "import json;print(','.join(json.load(open('out.json'))['stages_run']) or '-')")
  printf '%-24s %8.1f s %8.1f MiB  %s\n' "$name" "$wall" "$(echo "$rss/1024" | bc -l)" "$stages"
}
echo "aggfab run, embedded default scene, --fidelity $fid, $(nproc) cores"
measure cold run --fidelity "$fid" --out out
measure warm run --fidelity "$fid" --out out
# The embedded scene (the same file, compiled in), with only the design load changed.
cp "$default_scene" scene.toml
sed -i 's/^design_load_kpa = .*/design_load_kpa = 350.0/' scene.toml
measure load-only run scene.toml --fidelity "$fid" --out out
