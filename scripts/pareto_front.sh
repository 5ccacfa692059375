#!/usr/bin/env bash
# The accuracy side of the learned guess's accuracy-time front (issue 14, lever 4; the time side
# is docs/gnn.md, "Narrower and shallower networks"; the tables are in docs/learned_warm_start.md,
# "The accuracy-time front of the architecture"). Trains models/bending.json's recipe from
# scripts/train_models.sh (the same data commands and seeds, projection_correction encoding,
# log_energy loss, node weight 0.01, LR 1e-4, 60 epochs, patience 8, seed 1) at width x blocks
# 16x3, 32x1, 32x2 and the paper's 32x3, on the bending rod and the helix; evaluates each set of
# four models in one held-out run (as section 1 of that page evaluates models/bending.json),
# repeats the timed part, and benchmarks the same shapes' inference in one run. Models and tables
# go to out/pareto_front/ (never to models/). About 25 minutes on the shared 2-core machine
# (training, single-threaded: 5 minutes on the bending rod, 16 on the helix; rodsim train gives
# the same weights for any --threads).
# Usage: scripts/pareto_front.sh [bending|helix|timing|inference|table|all]   (default all)
#   needs build/bin/rodsim and build/bin/gnn_inference_bench
#   (cmake --build build -j1 --target rodsim gnn_inference_bench)
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/with_load.sh
which=${1:-all}
rodsim=./build/bin/rodsim
out=out/pareto_front
mkdir -p out/data $out
architectures=("16 3" "32 1" "32 2" "32 3")

front() {
  local scenario=$1 name=${1%_rod} scenes=$2 tolerances=$3 stopping=$4
  local train=out/data/${name}_projection_train.bin
  local validation=out/data/${name}_projection_validation.bin
  # The data commands of scripts/train_models.sh (deterministic, so made once and reused).
  [ -f "$train" ] || $rodsim generate --scenario "$scenario" --trajectories 256 --steps 50 \
    --seed 1 --encoding projection_correction --system-blocks --cg-tolerances 1e-2,1e-3,1e-4,1e-6 \
    --out "$train" --quiet --threads 1
  [ -f "$validation" ] || $rodsim generate --scenario "$scenario" --trajectories 100 --steps 50 \
    --seed 2 --encoding projection_correction --system-blocks --cg-tolerances 1e-2,1e-3,1e-4,1e-6 \
    --out "$validation" --quiet --threads 1
  local models=()
  for spec in "${architectures[@]}"; do
    read -r width blocks <<<"$spec"
    local model=$out/${name}_w${width}_b${blocks}.json
    if [ ! -f "$model" ]; then
      /usr/bin/time -f "$model: %e s" $rodsim train --data "$train" --validation "$validation" \
        --loss log_energy --energy-reference base --node-weight 0.01 --learning-rate 1e-4 \
        --epochs 60 --patience 8 --seed 1 --width "$width" --blocks "$blocks" --threads 1 \
        --out "$model" 2> "$out/${name}_w${width}_b${blocks}.log"
      tail -1 "$out/${name}_w${width}_b${blocks}.log"
    fi
    models+=("$model")
  done
  with_load "$out/heldout_${name}.md" $rodsim evaluate --study heldout --scenario "$scenario" \
    --models "$(IFS=,; echo "${models[*]}")" --scenes "$scenes" --tolerances "$tolerances" \
    --stopping "$stopping"
  # The time side in the simulation: the architecture study (inference ms per step measured
  # inside the learned warm start, projection time relative to zero's) at the first tolerance,
  # per_step, three times, because one run's times move with the shared machine's load.
  repeat_with_load 3 "$out/architecture_${name}.md" $rodsim evaluate --study architecture \
    --scenario "$scenario" --models "$(IFS=,; echo "${models[*]}")" --scenes "$scenes" \
    --tolerances "${tolerances%%,*}" --stopping per_step
}

if [ "$which" = all ] || [ "$which" = bending ]; then
  front bending_rod 20 1e-6,1e-3,1e-2 per_step,per_system
fi
if [ "$which" = all ] || [ "$which" = helix ]; then
  front helix 5 1e-6,1e-3 per_step
  # The shipped helix model beside the retrained paper network (the helix data's last bits
  # depend on the thread count on AVX-512 builds, so the retrained weights differ).
  with_load $out/heldout_helix_shipped.md $rodsim evaluate --study heldout --scenario helix \
    --models models/helix.json,$out/helix_w32_b3.json --scenes 5 --tolerances 1e-6,1e-3 \
    --stopping per_step
fi

# Times in the simulation move with the shared machine's load by more than the variants differ
# (one run's projection(4) ratio was 0.97, the next 1.25), so the held-out study at the first
# tolerance, per_step, is repeated (guesses interleaved per scene, as in one run) and summarised
# below; iteration counts are the same in every repeat (checked).
timing() {
  local scenario=$1 name=${1%_rod} scenes=$2 tolerance=$3 repeats=$4
  local models=()
  for spec in "${architectures[@]}"; do
    read -r width blocks <<<"$spec"
    models+=("$out/${name}_w${width}_b${blocks}.json")
  done
  repeat_with_load "$repeats" "$out/timing_${name}.md" $rodsim evaluate --study heldout \
    --scenario "$scenario" --models "$(IFS=,; echo "${models[*]}")" --scenes "$scenes" \
    --tolerances "$tolerance" --stopping per_step
  summarize "$name"
}

# The front's table from the timing repeats and the architecture runs. Wall-clock noise on a
# loaded machine only adds time, so the guess's and the inference's times per step are the
# minimum over the runs; the projection ratio (a ratio of two noisy times) is the median, with
# the range.
summarize() {
  local name=$1
  python3 - "$out/timing_${name}.md" "$out/architecture_${name}.md" <<'PY' > "$out/front_${name}.md"
import re, statistics, sys
timing, architecture = open(sys.argv[1]).read(), open(sys.argv[2]).read()
rows = {}
for line in timing.splitlines():
    cells = [c.strip() for c in line.strip("|").split("|")]
    if len(cells) == 13 and cells[1] == "per_step":
        rows.setdefault(cells[2], []).append(cells)
inference = {}
for line in architecture.splitlines():
    cells = [c.strip() for c in line.strip("|").split("|")]
    if len(cells) == 9 and cells[0].endswith(".json"):
        inference.setdefault(cells[0], []).append(float(cells[7]))
loads = [float(m) for m in re.findall(r"load average: ([0-9.]+)", timing)]
print("%d repeats, load average (1 min) %.1f-%.1f\n" % (len(rows["zero"]), min(loads), max(loads)))
print("| guess | CG it / step | vs zero | vs projection(4) | energy error | guess ms (min) "
      "| inference ms (min of the architecture runs) | projection ratio to zero (median, range) |")
print("|---|---:|---:|---:|---:|---:|---:|---:|")
projection = float(rows["projection(4)"][0][3])
for label, runs in rows.items():
    if ("outer iterations: zero" in label or label.startswith("galerkin")
            or label in ("previous", "extrapolation(1)")):
        continue
    assert len({r[3] for r in runs}) == 1, "iterations differ between repeats: " + label
    ratios = [float(r[11]) for r in runs]
    model = label.split()[1] if label.startswith("learned") else None
    print("| %s | %s | %s | %.3f | %s | %.4f | %s | %.2f (%.2f-%.2f) |" % (
        label, runs[0][3], runs[0][5], float(runs[0][3]) / projection, runs[0][6],
        min(float(r[9]) for r in runs),
        "%.4f" % min(inference[model]) if model in inference else "-",
        statistics.median(ratios), min(ratios), max(ratios)))
PY
}

if [ "$which" = table ]; then
  summarize bending
  summarize helix
fi
if [ "$which" = all ] || [ "$which" = bending ] || [ "$which" = timing ]; then
  timing bending_rod 20 1e-6 7
fi
if [ "$which" = all ] || [ "$which" = helix ] || [ "$which" = timing ]; then
  timing helix 5 1e-6 7
fi

# The time side for the same architectures (random weights: the time depends on the shape only),
# in one run so that the ratios share the load; docs/gnn.md's table takes the minimum CPU time.
if [ "$which" = all ] || [ "$which" = inference ]; then
{
  uptime
  ./build/bin/gnn_inference_bench \
    --benchmark_filter='BM_InferenceArchitecture/1000/(16/3|32/1|32/2|32/3)$' \
    --benchmark_repetitions=5 --benchmark_min_time=0.2
  uptime
} > $out/inference.txt 2>&1
fi
