#!/usr/bin/env bash
# Runs `dem bench` and the LIGGGHTS peer (../shared/bench/peer-liggghts.sh) back to back on the
# benchmark bed and prints one JSON line per run, so the ratios come from the same sitting.
# usage: benches/compare_peer.sh [STEPS_10K] [STEPS_100K] [STEPS_1M]
set -euo pipefail
cd "$(dirname "$0")/.."
s10=${1:-1000} s100=${2:-300} s1m=${3:-30}
# The shared peer script for the 10k cell; tiled beds through benches/peer_tiled.sh (the
# Debian LIGGGHTS refuses the deck's `replicate`).
peer() { if [ "$1" = 1 ] && [ "$2" = 1 ]; then ../shared/bench/peer-liggghts.sh "$@"; else benches/peer_tiled.sh "$@"; fi; }
cargo build --release -q -p dem-cli
dem=target/release/dem
run() { echo "$("$@")"; }
for case in "1 1 $s10" "10 1 $s100"; do
  set -- $case
  run peer "$1" "$2" "$3" 1
  run $dem bench --nx "$1" --ny "$2" --steps "$3" --threads 1
  run peer "$1" "$2" "$3" 2
  run $dem bench --nx "$1" --ny "$2" --steps "$3" --threads 2
done
run $dem bench --nx 10 --ny 1 --steps "$s100" --threads 1 --law eepa
if [ -n "$s1m" ] && [ "$s1m" != 0 ]; then
  /usr/bin/time -f '{"peak_rss_kb": %M, "what": "liggghts 1M"}' benches/peer_tiled.sh 10 10 "$s1m" 1
  /usr/bin/time -f '{"peak_rss_kb": %M, "what": "dem 1M"}' $dem bench --nx 10 --ny 10 --steps "$s1m" --threads 1
fi
