#!/usr/bin/env bash
# Runs a command on N Open MPI ranks on this machine: `bash scripts/mpirun.sh N kessler eval ...`.
# Handles what a container or a small machine needs: running as root (CI does),
# more ranks than cores (--oversubscribe), no process binding (each rank may run several threads)
# and no cross-memory-attach single copy (often not permitted in containers).
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: scripts/mpirun.sh N COMMAND [ARGS...]" >&2
  exit 2
fi
N="$1"
shift
command -v mpirun >/dev/null || { echo "scripts/mpirun.sh: mpirun not found (Debian: openmpi-bin)" >&2; exit 2; }
if [ "$(id -u)" -eq 0 ]; then
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fi
export OMPI_MCA_btl_vader_single_copy_mechanism="${OMPI_MCA_btl_vader_single_copy_mechanism:-none}"
exec mpirun --oversubscribe --bind-to none -np "$N" "$@"
