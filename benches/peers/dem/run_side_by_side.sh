#!/usr/bin/env bash
# run_side_by_side.sh -- aggfab's DEM and LIGGGHTS 3.8 on the same beds, in one run.
#
#   bash benches/peers/dem/run_side_by_side.sh          # from the repository root
#   QUICK=1 bash benches/peers/dem/run_side_by_side.sh  # fewer timed steps on both sides
#
# Copies the LIGGGHTS decks of ../shared/peers/dem to a scratch folder (shared/ is read-only),
# pours the 2,470-sphere bed and times 10,000 settled-bed steps on 1 and 2 MPI ranks; pours the
# 500 glued-sphere tetrapods (33 spheres each, fix multisphere, serial) and times 2,000 steps;
# then runs `cargo bench --bench dem_speed` (the same beds in aggfab) and prints the ratios.
# Needs: apt-get install -y liggghts python3-numpy python3-scipy (installed here if missing).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../../.." && pwd)
PEERS=${PEERS:-$ROOT/../shared/peers/dem}
[ -d "$PEERS" ] || PEERS=/work/shared/peers/dem
WORK=${WORK:-/tmp/aggfab-dem-side-by-side}
QUICK=${QUICK:-0}
NB=10000; NT=2000; [ "$QUICK" = 1 ] && { NB=3000; NT=1000; }
if ! command -v liggghts >/dev/null; then
  apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y liggghts python3-numpy python3-scipy
fi
# The decks' helpers need numpy and scipy: the first python3 on PATH may be another install
# (pyenv) without them, so fall back to Debian's, installing its packages if need be.
PY=python3
if ! $PY -c 'import numpy, scipy' 2>/dev/null; then
  PY=/usr/bin/python3
  $PY -c 'import numpy, scipy' 2>/dev/null ||
    { apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y python3-numpy python3-scipy; }
fi
rm -rf "$WORK"; mkdir -p "$WORK"; cp -r "$PEERS"/. "$WORK"/; cd "$WORK"
echo "# load at start: $(cat /proc/loadavg)"
[ -f tetrapod.multisphere ] || $PY make_tetrapod.py > tetrapod_geometry.txt
MPI2="mpirun --allow-run-as-root --oversubscribe -np 2"
loop() { grep -A0 "Loop time" "$1" | tail -1; }
# spheres: full pour (nbench small), then the timed settled-bed runs from the restart
liggghts -in pour_spheres.in -var tag sph -var nbench 100 -log log.sph_pour > sph_pour.out
$PY porosity.py sph_final.dump > sph_porosity.txt
liggghts -in pour_spheres.in -var stage 2 -var rin sph_final.restart -var nbench $NB -log none > bench_sph_np1.out
$MPI2 liggghts -in pour_spheres.in -var stage 2 -var rin sph_final.restart -var nbench $NB -var px 2 -var py 1 -var pz 1 -log none > bench_sph_np2.out
# tetrapods: pour (4 batches) without settling, then the timed run on the restart
liggghts -in pour_tetrapods.in -var stage 1 -var N 500 -var nb 4 -var tfall 0.35 -var tag tet -log log.tet_pour > tet_pour.out
liggghts -in pour_tetrapods.in -var stage 3 -var rin tet_pour.restart -var nbench $NT -log none > bench_tet_np1.out
$PY - "$WORK" <<'PY' > liggghts_rates.txt
import re, sys, glob, os
d = sys.argv[1]
rx = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")
for name in ["bench_sph_np1", "bench_sph_np2", "bench_tet_np1"]:
    txt = open(os.path.join(d, name + ".out")).read().split("BENCH_BEGIN")[-1]
    m = rx.search(txt)
    t, p, n, a = float(m.group(1)), int(m.group(2)), int(m.group(3)), int(m.group(4))
    rate = a * n / t
    if "tet" in name:
        rate /= 33.0
    print(f"LIGGGHTS {name} {rate:.4e}")
PY
cat liggghts_rates.txt
cat sph_porosity.txt
cd "$ROOT"
if [ "$QUICK" = 1 ]; then export DEM_BENCH_QUICK=1; fi
cargo bench --bench dem_speed 2>/dev/null | tee "$WORK/aggfab_speed.txt"
$PY - "$WORK" <<'PY'
import sys, re
d = sys.argv[1]
L = dict(l.split()[1:3] for l in open(d + "/liggghts_rates.txt") if l.startswith("LIGGGHTS"))
A = dict(l.split()[1:3] for l in open(d + "/aggfab_speed.txt") if l.startswith("RESULT"))
f = lambda x: float(x)
print("\n== side by side (settled beds, same contact springs and dt)")
print(f"spheres 1 core : aggfab {f(A['spheres_1thread_steps_per_s']):.3e}  LIGGGHTS 1 rank  {f(L['bench_sph_np1']):.3e}  ratio {f(A['spheres_1thread_steps_per_s'])/f(L['bench_sph_np1']):.2f}")
print(f"spheres 2 cores: aggfab {f(A['spheres_2threads_steps_per_s']):.3e}  LIGGGHTS 2 ranks {f(L['bench_sph_np2']):.3e}  ratio {f(A['spheres_2threads_steps_per_s'])/f(L['bench_sph_np2']):.2f}")
print(f"aggfab 2-thread speed-up {f(A['spheres_speedup_2threads']):.2f}; LIGGGHTS 2-rank speed-up {f(L['bench_sph_np2'])/f(L['bench_sph_np1']):.2f}")
print(f"tetrapods 1 core: aggfab 4-capsule {f(A['tetrapods_1thread_body_steps_per_s']):.3e} body-steps/s  LIGGGHTS 33-sphere multisphere {f(L['bench_tet_np1']):.3e}  ratio {f(A['tetrapods_1thread_body_steps_per_s'])/f(L['bench_tet_np1']):.2f}")
PY
echo "# load at end: $(cat /proc/loadavg)"
