#!/usr/bin/env bash
# Runs this deck under MPI: NP=4 ./run.sh  (default NP=2). Writes out/result.json, which
# `aggfab flow PACKING.json --from-palabos DECK` reads back into aggfab's report.
set -euo pipefail
cd "$(dirname "$0")"
[ -x ./permeability ] || ./build.sh
mkdir -p out
extra=()
[ "$(id -u)" = 0 ] && extra+=(--allow-run-as-root)
[ -n "${OVERSUBSCRIBE:-}" ] && extra+=(--oversubscribe)
exec mpirun "${extra[@]}" -np "${NP:-2}" ./permeability params.txt
