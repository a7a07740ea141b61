#!/usr/bin/env bash
# Opens an aggfab report in headless Chromium (apt install chromium), checks that the rendered
# DOM has every section and writes a screenshot. Usage:
#   scripts/report_check.sh [aggfab-out/report.html] [docs/figures/report.png]
# Without a report, runs the embedded default scene first (`aggfab run`, about a minute).
set -euo pipefail
cd "$(dirname "$0")/.."
page="${1:-aggfab-out/report.html}"
shot="${2:-docs/figures/report.png}"
if [ ! -f "$page" ]; then cargo run --release --quiet -- run > /dev/null; fi
profile="$(mktemp -d)"; trap 'rm -rf "$profile"' EXIT
flags=(--headless --no-sandbox --disable-gpu --no-first-run --disable-background-networking
  --disable-component-update --disable-sync --user-data-dir="$profile")
dom="$(chromium "${flags[@]}" --dump-dom "file://$(realpath "$page")" 2>/dev/null)"
for s in Part "Print (G-code)" Furnace Compensation Packing Verdict; do
  grep -q "$s" <<<"$dom" || { echo "rendered report lacks section: $s"; exit 1; }
done
echo "rendered: $(grep -o '<svg' <<<"$dom" | wc -l) figures, all sections present"
chromium "${flags[@]}" --window-size=1200,5600 --screenshot="$(realpath -m "$shot")" "file://$(realpath "$page")" 2>/dev/null
echo "screenshot: $shot"
