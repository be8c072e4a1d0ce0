#!/usr/bin/env bash
# Runs `lunar-dust bench` and LAMMPS (../shared/bench/lammps_rate.sh) on the standard "settle"
# problem back to back, alternately, ROUNDS times per case, and prints the medians and their
# ratio, and the median and range of each round's own ratio (the two runs of a round are a
# minute apart, so their ratio is the least disturbed by the machine's slow and fast spells).
# Machines here are noisy: only ratios measured side by side mean much.
#   usage: scripts/bench_vs_lammps.sh [ROUNDS] [CASES...]     CASES like 50000x2 (default: 10000x1 10000x2 50000x1 50000x2)
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-3}; shift || true
cases=("$@"); [ ${#cases[@]} -gt 0 ] || cases=(10000x1 10000x2 50000x1 50000x2)
lammps=../shared/bench/lammps_rate.sh
[ -x "$lammps" ] || { echo "needs $lammps (the shared benchmark kit)"; exit 1; }
cargo build --release --quiet
median() { sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
ours_rate() {
  ./target/release/lunar-dust bench --json --sizes "$1" --threads "$2" 2>/dev/null \
    | python3 -c 'import json,sys; print(json.load(sys.stdin)[0]["sphere_steps_per_s"])'
}
printf '%8s %7s %14s %14s %7s   %s\n' n threads lunar-dust LAMMPS ratio "ratio of each round (median, range)"
for c in "${cases[@]}"; do
  n=${c%x*}; t=${c#*x}; ours=(); theirs=(); ratios=()
  for ((r = 0; r < rounds; r++)); do
    # Which code runs first alternates: the first run of a round was seen to be favoured.
    if ((r % 2 == 0)); then
      o=$(ours_rate "$n" "$t"); l=$(bash "$lammps" "$n" "$t" | tail -n 1)
    else
      l=$(bash "$lammps" "$n" "$t" | tail -n 1); o=$(ours_rate "$n" "$t")
    fi
    ours+=("$o"); theirs+=("$l"); ratios+=("$(python3 -c "print($o/$l)")")
  done
  o=$(printf '%s\n' "${ours[@]}" | median); l=$(printf '%s\n' "${theirs[@]}" | median)
  rm=$(printf '%s\n' "${ratios[@]}" | median)
  lo=$(printf '%s\n' "${ratios[@]}" | sort -g | head -n 1); hi=$(printf '%s\n' "${ratios[@]}" | sort -g | tail -n 1)
  printf '%8s %7s %14.4e %14.4e %7.2f   %.2f (%.2f-%.2f)\n' "$n" "$t" "$o" "$l" \
    "$(python3 -c "print($o/$l)")" "$rm" "$lo" "$hi"
done
