#!/usr/bin/env bash
# Reproduces the curves and the fidelity table of docs/dem_bridge.md (issue 5).
#
# 1. Sphericity of every swept shape from `aggfab shape ... --json` (sphericity.csv).
# 2. The sweeps through `aggfab::dem_bridge::validate` (benches/dem_bridge_curves.rs): one
#    JSON line and one CSV row per finished run in docs/figures/dem_bridge/, resumable (a run
#    already recorded is skipped), then the Markdown tables on stdout and the SVG figures.
#
# Usage: scripts/dem_bridge_curves.sh [shapes|tetrapod|star|fidelity|report|all]
# Runs niced, one DEM thread each (the numbers in the docs were measured that way on a shared
# 2-core machine; wall times scale with the load, which every record carries).
set -euo pipefail
cd "$(dirname "$0")/.."
what="${1:-all}"
out="${CURVES_OUT:-docs/figures/dem_bridge}"
mkdir -p "$out"
bin=target/release/aggfab
tetrapod_ar="1.1,1.5,2,2.5,3,4,4.5,5,6"
star_ar="1.1,1.5,2,3,4,6,8,11"

bench() {
    CURVES_OUT="$out" CURVES_THREADS="${CURVES_THREADS:-1}" nice -n 10 \
        cargo bench --bench dem_bridge_curves
}

shapes() {
    cargo build --release
    {
        echo "shape,ar,dp_mm,volume_mm3,sphericity,convexity"
        for ar in ${tetrapod_ar//,/ }; do
            "$bin" shape tetrapod --ar "$ar" --volume 733 --json |
                python3 -c 'import json,sys; d=json.load(sys.stdin); print(",".join(str(d[k]) for k in ("kind","ar","dp_mm","volume_mm3","sphericity","convexity")))'
        done
        for ar in ${star_ar//,/ }; do
            "$bin" shape star --ar "$ar" --dp 5 --json |
                python3 -c 'import json,sys; d=json.load(sys.stdin); print(",".join(str(d[k]) for k in ("kind","ar","dp_mm","volume_mm3","sphericity","convexity")))'
        done
    } >"$out/sphericity.csv"
    echo "wrote $out/sphericity.csv"
}

case "$what" in
shapes) shapes ;;
tetrapod)
    CURVES_SWEEP=tetrapod CURVES_AR="$tetrapod_ar" CURVES_SEEDS=1,2 bench
    # A third seed where the curve turns (near-spheres).
    CURVES_SWEEP=tetrapod CURVES_AR=1.1,1.5,2 CURVES_SEEDS=1,2,3 bench
    ;;
star) CURVES_SWEEP=star CURVES_AR="$star_ar" CURVES_SEEDS=1,2,3 bench ;;
fidelity)
    # The study tetrapod poured at every preset: at the body count of the fast preset's bed
    # (283, 100 mm), then each at its own bed (283, 566, 991 bodies; paper ~10 min a seed).
    CURVES_SWEEP=fidelity CURVES_CASES=pour-tetrapod-4.5 CURVES_COUNT=283 CURVES_SEEDS=1,2 bench
    CURVES_SWEEP=fidelity CURVES_CASES=pour-tetrapod-4.5 CURVES_SEEDS=1,2 bench
    ;;
report) CURVES_SWEEP=report bench ;;
all)
    shapes
    "$0" tetrapod
    "$0" star
    "$0" fidelity
    ;;
*)
    echo "usage: $0 [shapes|tetrapod|star|fidelity|report|all]" >&2
    exit 2
    ;;
esac
