#!/usr/bin/env bash
# The LIGGGHTS peer on a tiled bed. Debian's LIGGGHTS 3.8 refuses the deck's `replicate`
# ("Illegal replicate command"), so this writes the tiled bed as one data file and runs the same
# deck (../shared/bench/in.liggghts.bench) with nx = ny = 1. Prints the peer script's JSON line.
# usage: benches/peer_tiled.sh NX NY STEPS RANKS
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
bench=$(cd "$here/../../shared/bench" && pwd)
nx=${1:-1} ny=${2:-1} steps=${3:-1000} ranks=${4:-1}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
n=$(( $(awk -F, 'NR>2' "$bench/bed10k.csv" | wc -l) * nx * ny ))
{
  echo "benchmark bed tiled ${nx}x${ny}"; echo
  echo "$n atoms"; echo "1 atom types"; echo
  awk -v nx="$nx" 'BEGIN{printf "0 %.17g xlo xhi\n", 0.025*nx}'
  awk -v ny="$ny" 'BEGIN{printf "0 %.17g ylo yhi\n", 0.025*ny}'
  echo "0 0.04 zlo zhi"; echo
  echo "Atoms"; echo
  awk -F, -v nx="$nx" -v ny="$ny" 'NR>2 {x[NR]=$2; y[NR]=$3; z[NR]=$4; m=NR}
    END { id=0; for (ty=0; ty<ny; ty++) for (tx=0; tx<nx; tx++) for (k=3; k<=m; k++) {
      id++; printf "%d 1 0.001 2500 %.17g %.17g %.17g\n", id, x[k]+0.025*tx, y[k]+0.025*ty, z[k] } }' "$bench/bed10k.csv"
} > "$work/bed.liggghts"
cd "$work"
if [ "$ranks" -gt 1 ]; then run=(mpirun --allow-run-as-root --oversubscribe -np "$ranks" liggghts); else run=(liggghts); fi
OMP_NUM_THREADS=1 "${run[@]}" -in "$bench/in.liggghts.bench" -var data bed.liggghts -var nx 1 -var ny 1 \
  -var nsteps "$steps" -log log.txt -screen none >/dev/null 2>&1 || { tail -20 log.txt >&2; exit 1; }
loop=$(grep 'Loop time' log.txt | sed -n 2p | awk '{print $4}')
cn=$(awk '/^ *Step +Atoms +KinEng +c?_?cnavg/{f=1;next} f{print $4; exit}' log.txt)
python3 -c "import json,sys; n,s,l,r,c=int(sys.argv[1]),int(sys.argv[2]),float(sys.argv[3]),int(sys.argv[4]),sys.argv[5]; print(json.dumps({'code':'liggghts-3.8','particles':n,'steps':s,'ranks':r,'loop_s':l,'particle_steps_per_s':n*s/l,'coordination':None if c=='' else float(c)}))" "$n" "$steps" "$loop" "$ranks" "${cn:-}"
