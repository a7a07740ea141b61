#!/usr/bin/env bash
# Bounded fuzzing of aggfab's input surfaces (issue 7). Not part of CI's default test.
#
#   scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET ...]      (default 60 s, every target)
#
# Installs cargo-fuzz if missing (it needs nightly features; RUSTC_BOOTSTRAP=1 lets the stable
# toolchain provide them), builds with optimisations and debug assertions (overflow checks
# included: a wrapped integer is a finding too), runs each target for the given time at low
# priority (nice 10: the machine is shared), seeded from fuzz/seeds/<target>/ and the repository's own fixtures, and
# prints one line per target: executions, findings of this run (crash, timeout > 10 s, out of
# memory > 2 GiB), seconds. A finding stops that target and lands in fuzz/artifacts/<target>/;
# minimise it with `cargo fuzz tmin <target> <file>`, fix it, and keep the minimised input under
# tests/fixtures/fuzz/<target>/ (tests/it/fuzz_regressions.rs replays them all).
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-60}
shift || true
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz
export RUSTC_BOOTSTRAP=1
if [ "$#" -gt 0 ]; then targets="$*"; else targets=$(cd fuzz && cargo fuzz list); fi
# Seeds beyond fuzz/seeds/<target>: the fixtures the target's parser reads in real use.
extra_seeds() {
  case "$1" in
    stl_reader) echo tests/corpus/stl/refused tests/corpus/stl/repaired ;;
    profiles) echo profiles/furnace profiles/material profiles/printer profiles/scenes tests/corpus/thermal tests/corpus/dem ;;
    scene_parser) echo profiles/scenes tests/corpus/run tests/corpus/dem ;;
    capsule_json) echo tests/corpus/shape ;;
  esac
}
for t in $targets; do (cd fuzz && nice -n 10 cargo fuzz build -O -a "$t" >/dev/null); done
printf '%-14s %12s %9s %8s\n' target executions findings seconds
for t in $targets; do
  log=$(mktemp)
  art=fuzz/artifacts/$t
  mkdir -p "$art" "fuzz/corpus/$t"
  before=$(ls "$art")
  seeds=()
  [ -d "fuzz/seeds/$t" ] && seeds+=("../fuzz/seeds/$t")
  for d in $(extra_seeds "$t"); do seeds+=("../$d"); done
  status=0
  (cd fuzz && nice -n 10 cargo fuzz run -O -a "$t" "corpus/$t" "${seeds[@]}" -- \
      -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1) \
      >"$log" 2>&1 || status=$?
  runs=$(grep -Eo 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -Eo '[0-9]+$' | tail -1)
  new=$(comm -13 <(echo "$before" | sort) <(ls "$art" | sort) | grep -E '^(crash|timeout|oom|leak)-' || true)
  printf '%-14s %12s %9s %8s\n' "$t" "${runs:-?}" "$(echo -n "$new" | grep -c . || true)" "$secs"
  for f in $new; do echo "  finding: $art/$f"; done
  if [ "$status" -ne 0 ] && [ -z "$new" ]; then
    echo "  $t stopped with status $status; last lines:"; tail -5 "$log" | sed 's/^/    /'
  fi
  if [ -n "$new" ]; then
    grep -E '^(==[0-9]+==|thread .* panicked|SUMMARY)' "$log" | head -5 | sed 's/^/    /'
  fi
  rm -f "$log"
done
