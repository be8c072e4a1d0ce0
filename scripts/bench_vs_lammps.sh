#!/usr/bin/env bash
# Runs `lunar-dust bench` and LAMMPS (bench/lammps_rate.sh, the deck bench/lammps/in.settle) on
# the benchmark problem "settle" (bench/README.md) back to back, alternately, ROUNDS times per
# case, and prints the medians and their ratio, and the median and range of each round's own
# ratio (the two runs of a round are a minute apart, so their ratio is the least disturbed by
# the machine's slow and fast spells).
# Shared virtual machines are noisy: only ratios measured side by side mean much. Each run's
# steal (the share of the machine's CPU time the hypervisor gave to other guests meanwhile,
# from /proc/stat) is printed with it, and the summary gives the rounds in which neither run
# lost more than 1 %.
#   usage: scripts/bench_vs_lammps.sh [ROUNDS] [CASES...]     CASES like 50000x2 (default: 10000x1 10000x2 50000x1 50000x2)
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-3}; shift || true
cases=("$@"); [ ${#cases[@]} -gt 0 ] || cases=(10000x1 10000x2 50000x1 50000x2)
lammps=bench/lammps_rate.sh
[ -f "$lammps" ] || { echo "needs $lammps (run from a full checkout)"; exit 1; }
cargo build --release --quiet
median() { sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
# steal and total CPU ticks of the whole machine now (the 8th field of /proc/stat's cpu line).
ticks() { awk '/^cpu /{s=0; for (i = 2; i <= 9; i++) s += $i; print $9, s; exit}' /proc/stat 2>/dev/null || echo "0 0"; }
# percent of the ticks between two readings that were stolen
steal() { python3 -c "s0,t0,s1,t1=map(int,'$1 $2'.split()); print('%.1f' % (100*(s1-s0)/(t1-t0) if t1>t0 else 0))"; }
ours_rate() {
  ./target/release/lunar-dust bench --json --sizes "$1" --threads "$2" 2>/dev/null \
    | python3 -c 'import json,sys; print(json.load(sys.stdin)[0]["sphere_steps_per_s"])'
}
summary=()
for c in "${cases[@]}"; do
  n=${c%x*}; t=${c#*x}; ours=(); theirs=(); ratios=(); calm=()
  run_ours() { local a; a=$(ticks); o=$(ours_rate "$n" "$t"); so=$(steal "$a" "$(ticks)"); }
  run_lammps() { local a; a=$(ticks); l=$(bash "$lammps" "$n" "$t" | tail -n 1); sl=$(steal "$a" "$(ticks)"); }
  for ((r = 0; r < rounds; r++)); do
    # Which code runs first alternates: the first run of a round was seen to be favoured.
    if ((r % 2 == 0)); then run_ours; run_lammps; else run_lammps; run_ours; fi
    q=$(python3 -c "print($o/$l)")
    ours+=("$o"); theirs+=("$l"); ratios+=("$q")
    python3 -c "exit(0 if max($so, $sl) <= 1.0 else 1)" && calm+=("$q")
    printf '%8s %7s  round %2d: lunar-dust %.4e (steal %4s %%)  LAMMPS %.4e (steal %4s %%)  ratio %.2f\n' \
      "$n" "$t" "$r" "$o" "$so" "$l" "$sl" "$q"
  done
  o=$(printf '%s\n' "${ours[@]}" | median); l=$(printf '%s\n' "${theirs[@]}" | median)
  rm=$(printf '%s\n' "${ratios[@]}" | median)
  lo=$(printf '%s\n' "${ratios[@]}" | sort -g | head -n 1); hi=$(printf '%s\n' "${ratios[@]}" | sort -g | tail -n 1)
  cm="-"; [ ${#calm[@]} -eq 0 ] || cm=$(printf '%s\n' "${calm[@]}" | median | xargs printf '%.2f')
  summary+=("$(printf '%8s %7s %14.4e %14.4e %7.2f   %.2f (%.2f-%.2f)   %s of %s: %s' "$n" "$t" "$o" "$l" \
    "$(python3 -c "print($o/$l)")" "$rm" "$lo" "$hi" "${#calm[@]}" "$rounds" "$cm")")
done
echo
printf '%8s %7s %14s %14s %7s   %-28s %s\n' n threads lunar-dust LAMMPS ratio "each round (median, range)" \
  "rounds with steal <= 1 % in both runs: median ratio"
printf '%s\n' "${summary[@]}"
