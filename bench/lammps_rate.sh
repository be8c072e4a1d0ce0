#!/usr/bin/env bash
# Runs the benchmark problem "settle" in LAMMPS (bench/lammps/in.settle) on the bottom N
# spheres of data/bench/bed100k.xyz.gz with THREADS MPI ranks, and prints LAMMPS's
# sphere-steps per second as the last line (N * STEPS / the timed run's wall time).
#   usage: bench/lammps_rate.sh N THREADS [STEPS]      e.g. bench/lammps_rate.sh 10000 2
# Installs Debian's lammps and openmpi-bin if `lmp` or `mpirun` is missing (needs root).
# Debian's LAMMPS is built without OpenMP, so threads are MPI ranks.
set -euo pipefail
N=${1:?usage: bench/lammps_rate.sh N THREADS [STEPS]}
THREADS=${2:-1}
STEPS=${3:-2000}
WARM=200
here=$(dirname "$(readlink -f "$0")")
root=$(dirname "$here")

if ! command -v lmp >/dev/null || ! command -v mpirun >/dev/null; then
  echo "installing lammps and openmpi-bin (Debian)" >&2
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    lammps openmpi-bin >/dev/null
fi

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 "$here/subset.py" "$root/data/bench/bed100k.xyz.gz" "$N" "$work/bed.data"

# Open MPI as root, on this host only: shared memory between the ranks, and its own
# out-of-band channel on loopback.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_btl=self,vader OMPI_MCA_btl_vader_single_copy_mechanism=none
export OMPI_MCA_oob_tcp_if_include=lo
if ! mpirun --oversubscribe -np "$THREADS" --bind-to core \
    lmp -log "$work/log.lammps" -screen none -in "$here/lammps/in.settle" \
    -var data "$work/bed.data" -var warm "$WARM" -var steps "$STEPS" >"$work/mpirun.out" 2>&1; then
  cat "$work/mpirun.out" >&2
  tail -n 20 "$work/log.lammps" >&2 || true
  exit 1
fi

# The log has one "Loop time of T on P procs for S steps with N atoms" line per run:
# the warm-up, the timed run, the closing count of contacts.
secs=$(grep '^Loop time of' "$work/log.lammps" | sed -n 2p | awk '{print $4}')
contacts=$(awk '/c_contacts_mean/ {getline; print $NF}' "$work/log.lammps" | tail -n 1)
echo "LAMMPS settle N=$N threads=$THREADS steps=$STEPS timed_s=$secs contacts_per_sphere=$contacts"
python3 -c "print($N * $STEPS / $secs)"
