#!/usr/bin/env bash
# How held-out fit and success grow with demos per task (the zoo's data study).
#
#   benchmarks/demos_per_task.sh DEMOS OUT [STEPS] [COUNTS] [BACKBONE]
#
# DEMOS holds the study's tasks' demo files, collected with more demos per task than the
# largest count (the demos past it, or the last $HELD_OUT of each file, are the held-out set
# every count is measured on), e.g.
#   lexibench demos collect --suite seen --per-task 110 --workers 2 --out DEMOS \
#       --task close_jar --task place_shape_in_shape_sorter --task slide_block_to_color_target
# For each count N (default "10 20 50 100") it trains BACKBONE (default rvt2) for STEPS
# (default 2500) steps on the first N demos of each task, two trainings side by side with one
# thread each, then measures every checkpoint's fit on its training demos and on the held-out
# ones (benchmarks/diagnose_fit.py) and its success on the study's tasks
# (lexibench run, 3 seeds x 5 episodes). OUT/N/ holds the checkpoint, fit.json and the run;
# OUT/summary.txt the table.
set -euo pipefail
demos=${1:?usage: demos_per_task.sh DEMOS OUT [STEPS] [COUNTS] [BACKBONE]}
out=${2:?usage: demos_per_task.sh DEMOS OUT [STEPS] [COUNTS] [BACKBONE]}
steps=${3:-2500}
counts=(${4:-10 20 50 100})
backbone=${5:-rvt2}
here=$(cd "$(dirname "$0")/.." && pwd)
lexibench="$here/.venv/bin/lexibench"
python="$here/.venv/bin/python"
tasks=$(cd "$demos" && ls *.h5 | sed 's/\.h5$//' | paste -sd, -)
# the held-out set: the last HELD_OUT demos of each file (default: every demo past the largest
# count), the same demos for every count
held_out=${HELD_OUT:-$("$python" -c "import json, sys; print(min(len(json.load(open(f))['episodes']) for f in sys.argv[2:]) - int(sys.argv[1]))" \
  "$(printf '%s\n' "${counts[@]}" | sort -n | tail -1)" "$demos"/*.json)}
[ "$held_out" -gt 0 ] || { echo "error: $demos holds no demos past the largest count" >&2; exit 2; }
mkdir -p "$out"

train() {  # N; a finished checkpoint is kept, an interrupted one resumed
  local ckpt="$out/$1/ckpt" resume=()
  if [ -f "$ckpt/checkpoint.json" ]; then
    grep -q '"finished": true' "$ckpt/checkpoint.json" && return 0
    resume=(--resume)
  fi
  "$lexibench" train policy --backbone "$backbone" --suite seen --demos "$demos" --per-task "$1" \
    --steps "$steps" --lr 1e-3 --seed 0 --threads 1 --quiet --out "$ckpt" "${resume[@]}" >> "$out/$1/train.log" 2>&1
}
for ((i = 0; i < ${#counts[@]}; i += 2)); do
  for n in "${counts[@]:i:2}"; do mkdir -p "$out/$n"; train "$n" & done
  wait
done
for n in "${counts[@]}"; do
  "$python" "$here/benchmarks/diagnose_fit.py" --checkpoint "$out/$n/ckpt" --demos "$demos" \
    --tasks ${tasks//,/ } --held-out "$held_out" --json "$out/$n/fit.json" > /dev/null
  [ -f "$out/$n/run/manifest.json" ] && resume=--resume || resume=
  "$lexibench" run --suite seen --tasks "$tasks" --backbone "$backbone" \
    --backbone-option "checkpoint=$out/$n/ckpt" --seeds 0,1,2 --episodes 5 --workers 2 --quiet \
    --json --out "$out/$n/run" $resume > "$out/$n/run.json"
done
"$python" - "$out" "${counts[@]}" <<'EOF' | tee "$out/summary.txt"
import json, sys
out, counts = sys.argv[1], sys.argv[2:]
print(f"{'demos/task':>10} {'train cm':>9} {'held-out cm':>12} {'held-out <2cm':>14} {'held-out rot deg':>17} "
      f"{'success %':>10}  per task")
for n in counts:
    fit = json.load(open(f"{out}/{n}/fit.json"))["log"][0]
    run = json.load(open(f"{out}/{n}/run.json"))
    tr, ho = fit["train"], fit["held_out"]
    seen = [g for g in run["groups"] if g["group"] == "seen"][0]
    tasks = {r["task"]: round(r["mean"], 1) for r in run["per_task"]}
    print(f"{n:>10} {tr['position_median_cm']:>9} {ho['position_median_cm']:>12} {ho['position_under_2cm']:>14} "
          f"{ho['rotation_median_deg']:>17} {seen['mean']:>5.1f} ± {seen['std']:<4.1f}  {tasks}")
EOF
