#!/bin/bash
# The benchmarks of docs/BENCHMARKS.md, on an otherwise idle machine:
#   drivers/run_benchmarks.sh [--dry-run] [OUTDIR] [DT]      (default runs/bench, 2.5e-10 s)
# Three repeats of the paper-resolution Al-Al step on 1 and 2 ranks, of the
# doubled case on 2 ranks and of two 1-rank runs at once (what sharing the
# machine costs a process, the bound on scaling), the memory runs (N, 4N,
# 16N), the solver studies (the 1 us system is kept in OUTDIR/ppe1us, the
# compressible projection's in OUTDIR/ppe1us_compressible, and
# reused by later calls), the scaling model's windows with PETSc's -log_view
# (OUTDIR/scaling/bench_2rank.json, logview_2rank.txt; the 3D SAV1 window's
# bench_3d_2rank.json, logview_3d_2rank.txt), the cost per pair (three 2D
# and three 3D SAV1 windows and three 2D ones at the 3D's pairs per rank in
# turn, OUTDIR/per_pair/2d_*.json, 3d_*.json, large2d_*.json)
# and the floor of a numpy step (OUTDIR/floor.json, drivers/bench_operators.py);
# then drivers/bench_summary.py prints the medians
# and the targets. Keep a set for the documents' tables by copying its JSON
# files to docs/data/bench, OUTDIR/per_pair to docs/data/bench/per_pair and
# OUTDIR/scaling to docs/data/scaling (then drivers/update_docs.py). --dry-run
# prints the commands and runs nothing.
source "$(dirname "$0")/../scripts/run_common.sh"  # --help, --dry-run ($DRY, into), MPI environment
OUT=${1:-runs/bench}
DT=${2:-2.5e-10}
$DRY mkdir -p "$OUT/scaling" "$OUT/per_pair"
CASE=cases/howell_ball_al_al.toml
BENCH=(drivers/bench_step.py --dt "$DT" --advance 100 --steps 40 --set "output.times=[]" --json)
for k in 1 2 3; do
  into "$OUT/paper_1rank_$k.json" $PY "${BENCH[@]}" $CASE
  into "$OUT/paper_2rank_$k.json" mpirun -n 2 $PY "${BENCH[@]}" $CASE
  into "$OUT/double_2rank_$k.json" mpirun -n 2 $PY "${BENCH[@]}" cases/howell_ball_al_al_double.toml
  into "$OUT/concurrent_1rank_${k}a.json" $PY "${BENCH[@]}" $CASE &
  into "$OUT/concurrent_1rank_${k}b.json" $PY "${BENCH[@]}" $CASE
  wait
done
MEM=(drivers/bench_step.py $CASE --dt "$DT" --advance 10 --steps 10 --set "output.times=[]" --json)
into "$OUT/mem_N.json" $PY "${MEM[@]}" --set numerics.dx=2e-4
into "$OUT/mem_4N.json" $PY "${MEM[@]}"
into "$OUT/mem_16N.json" $PY "${MEM[@]}" --set numerics.dx=5e-5
if [ -f "$OUT/ppe1us/ppe_A.bin" ]; then SYSTEM=(--load "$OUT/ppe1us"); else SYSTEM=($CASE --time 1e-6 --dt "$DT" --save "$OUT/ppe1us"); fi
into "$OUT/solver_study_2rank_1.json" mpirun -n 2 $PY drivers/solver_study.py "${SYSTEM[@]}" --json
for k in 2 3; do
  into "$OUT/solver_study_2rank_$k.json" mpirun -n 2 $PY drivers/solver_study.py --load "$OUT/ppe1us" --json
done
# The same with the compressible projection's system (E27) at 1 us.
if [ -f "$OUT/ppe1us_compressible/ppe_A.bin" ]; then SYSTEM=(--load "$OUT/ppe1us_compressible"); else
  SYSTEM=($CASE --time 1e-6 --dt "$DT" --set numerics.projection=compressible --save "$OUT/ppe1us_compressible"); fi
into "$OUT/solver_study_compressible_2rank_1.json" mpirun -n 2 $PY drivers/solver_study.py "${SYSTEM[@]}" --json
for k in 2 3; do
  into "$OUT/solver_study_compressible_2rank_$k.json" mpirun -n 2 $PY drivers/solver_study.py \
    --load "$OUT/ppe1us_compressible" --json
done
# The scaling model's window (drivers/scaling_model.py): the 2-rank window with
# PETSc's log, kept up to its option table (the build's paths after it are not needed).
into "$OUT/scaling/bench_2rank.json" mpirun -n 2 $PY "${BENCH[@]}" $CASE -log_view ":$OUT/scaling/logview_full.txt"
$DRY sed -i '/^#End of PETSc Option Table entries/q' "$OUT/scaling/logview_full.txt"
$DRY mv "$OUT/scaling/logview_full.txt" "$OUT/scaling/logview_2rank.txt"
# The 3D model's window: SAV1 on the 3D sphere-plate case at 0.5 mm (29824
# particles), 100 steps of 0.5 ns past contact, 80 timed (the 2D SAV1
# window's u dt / dx: 0.1 mm and 0.1 ns); kept the same way.
WINDOW_3D=(drivers/bench_step.py cases/sphere_plate_steel_al_3d_coarse.toml --set numerics.dx=5e-4
           --set numerics.scheme=sav1 --dt 5e-10 --advance 100 --steps 80 --json)
into "$OUT/scaling/bench_3d_2rank.json" mpirun -n 2 $PY "${WINDOW_3D[@]}" -log_view ":$OUT/scaling/logview_full.txt"
$DRY sed -i '/^#End of PETSc Option Table entries/q' "$OUT/scaling/logview_full.txt"
$DRY mv "$OUT/scaling/logview_full.txt" "$OUT/scaling/logview_3d_2rank.txt"
# The cost per pair, 2D against 3D (bench_summary.py --part per_pair): the
# paper-resolution 2D case with SAV1, the 3D window, and the 2D case at the
# 3D window's pairs per rank (dx 0.1 mm / sqrt(6.07), the step with it), in turn.
WINDOW_2D=(drivers/bench_step.py $CASE --set numerics.scheme=sav1 --dt 1e-10 --advance 100 --steps 80 --json)
LARGE_2D=(drivers/bench_step.py $CASE --set numerics.scheme=sav1 --set numerics.dx=4.06e-5 --dt 4.06e-11
          --advance 100 --steps 80 --json)
for k in 1 2 3; do
  into "$OUT/per_pair/2d_$k.json" mpirun -n 2 $PY "${WINDOW_2D[@]}"
  into "$OUT/per_pair/3d_$k.json" mpirun -n 2 $PY "${WINDOW_3D[@]}"
  into "$OUT/per_pair/large2d_$k.json" mpirun -n 2 $PY "${LARGE_2D[@]}"
done
# The floor of a step in numpy, on a rank's share of the paper case on 2 ranks.
into "$OUT/operators.txt" $PY drivers/bench_operators.py --side 95 --repeat 20 --save "$OUT/floor.json"
$DRY $PY drivers/bench_summary.py "$OUT"
$DRY $PY drivers/bench_summary.py "$OUT/per_pair" --part per_pair
