# Sourced by the run scripts of drivers/ (run_validation.sh, run_benchmarks.sh):
# strict mode, the repository's top as the working directory, the script's
# own --help (its header comment) and --dry-run, and the MPI environment.
#   $DRY COMMAND...      runs COMMAND, or with --dry-run prints it shell-quoted
#   into FILE COMMAND... runs COMMAND with its output in FILE (--dry-run: prints both)
set -euo pipefail
cd "$(dirname "$0")/.."
DRY=""
case "${1:-}" in
  -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; exit 0 ;;
  --dry-run) DRY=show; shift ;;
esac
show() { printf '%q ' "$@"; echo; }
into() { local file=$1; shift; if [ -n "$DRY" ]; then printf '%q ' "$@"; echo "> $file"; else "$@" > "$file"; fi; }
PY=.venv/bin/python
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
export OMPI_MCA_btl_vader_single_copy_mechanism=none OMP_NUM_THREADS=1
