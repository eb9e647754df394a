#!/usr/bin/env bash
# Learning to match on real hand-held frames, on one CUDA device (about 8 minutes at most):
#   1. the hold-out split of hololens_mini (views 60-74 held out, 56-59 left out; experiments/README.md,
#      "Learning on real hand-held frames"),
#   2. the pretraining of the real-frame recipe (experiment=pretrain_matching: the scattered built-in
#      scenes with model/loss=scale_free),
#   3. two fine-tunings side by side on the device, STEPS steps at SIZE with a checkpoint every EVERY
#      steps, both with data=blendedmvs's schedule (conf/schedule/blendedmvs.yaml): the real-frame recipe
#      (its default loss, model/loss=scale_free, from the weights of 2) and the paper's loss from scratch,
#   4. the source-view ablation of every checkpoint, all at once (python -m mscvp_lit.diagnose sources
#      --device cuda),
#   5. their table (scripts/ablation_table.py) in $OUT/table.md.
# Every step runs under `timeout`; a timed-out fine-tuning still has its checkpoints so far ablated.
# Exit status: 0 all steps passed, 1 some step failed, 2 no CUDA device (CUDA=0 runs on the CPU, for a
# dry run with small STEPS) or no data.
# Usage: scripts/gpu_real_frames.sh   (environment: DATA, STEPS=2000, EVERY=500, SIZE=256,384, SEED=42,
#        PRETRAIN_STEPS=900, OUT=outputs/gpu_real_frames, PY=.venv/bin/python, TRAIN_LIMIT=210 seconds per
#        fine-tuning). CPU dry run: CUDA=0 PRETRAIN_STEPS=10 STEPS=20 EVERY=10 SIZE=64,96 scripts/gpu_real_frames.sh
set -uo pipefail
cd "$(dirname "$0")/.."
PY="${PY:-.venv/bin/python}"
export WANDB_MODE="${WANDB_MODE:-offline}"
STEPS="${STEPS:-2000}"
EVERY="${EVERY:-500}"
SIZE="${SIZE:-256,384}"
SEED="${SEED:-42}"
PRETRAIN_STEPS="${PRETRAIN_STEPS:-900}"
OUT="${OUT:-outputs/gpu_real_frames}"
TRAIN_LIMIT="${TRAIN_LIMIT:-210}"
CUDA="${CUDA:-1}"
if [ -z "${DATA:-}" ]; then
    for candidate in ../shared/data/hololens_mini shared/data/hololens_mini; do
        [ -d "$candidate" ] && DATA="$candidate" && break
    done
fi
if [ ! -d "${DATA:-}" ]; then
    echo "no hololens_mini data${DATA:+ at $DATA}: set DATA=<folder with hololens000/ and the split lists>" >&2
    exit 2
fi
# OUT is replaced on every run: only a folder this script wrote (it holds the marker) is removed
if [ -e "$OUT" ] && [ ! -e "$OUT/.gpu_real_frames" ]; then
    echo "OUT=$OUT exists and was not written by this script: give another OUT" >&2
    exit 2
fi
source scripts/steps.sh

if [ "$CUDA" = 1 ]; then
    if ! "$PY" -c "import sys, torch; sys.exit(0 if torch.cuda.is_available() else 1)"; then
        echo "no CUDA device visible to torch (CUDA=0 for a CPU dry run)" >&2
        exit 2
    fi
    "$PY" -c "import torch; print('torch', torch.__version__, 'on', torch.cuda.get_device_name())"
    trainer=(trainer=gpu)
    device=cuda
else
    trainer=()
    device=cpu
fi
rm -rf "$OUT"
mkdir -p "$OUT"
touch "$OUT/.gpu_real_frames"
split="$OUT/split"
step 30 "hold-out split" "$PY" -m mscvp_lit.data.holdout "$DATA" "$split" --scan hololens000 --val-first 60 --gap 4

# the real-frame recipe's pretraining (experiments/README.md, "Pretraining that matches": 900 steps)
step 180 "pretraining" "$PY" -m mscvp_lit "${trainer[@]}" experiment=pretrain_matching \
    "+trainer.max_steps=$PRETRAIN_STEPS" logger=csv test=false "seed=$SEED" "hydra.run.dir=$OUT/pretrain"

finetune() {
    # finetune NAME OVERRIDES...: STEPS steps on the split, a checkpoint every EVERY steps
    local name="$1"
    shift
    step "$TRAIN_LIMIT" "fine-tuning $name" "$PY" -m mscvp_lit "${trainer[@]}" data=blendedmvs "data.root=$split" \
        "data.train_resize=[$SIZE]" data.batch_size=1 data.num_workers=2 "+trainer.max_steps=$STEPS" \
        trainer.check_val_every_n_epoch=null "+trainer.val_check_interval=$EVERY" test=false logger=csv \
        "seed=$SEED" "hydra.run.dir=$OUT/$name" \
        "+callbacks.every_n_steps._target_=lightning.pytorch.callbacks.ModelCheckpoint" \
        "+callbacks.every_n_steps.dirpath=$OUT/$name/steps" "+callbacks.every_n_steps.filename='step{step:06d}'" \
        "+callbacks.every_n_steps.every_n_train_steps=$EVERY" "+callbacks.every_n_steps.save_top_k=-1" \
        "+callbacks.every_n_steps.monitor=null" "+callbacks.every_n_steps.auto_insert_metric_name=false" "$@" \
        > "$OUT/$name.log" 2>&1
}
# the two fine-tunings share the device (each leaves most of it idle at batch size 1); logs in $OUT/<name>.log
finetune scale_free "init_from=$OUT/pretrain/checkpoints/last.ckpt" &
scale_free=$!
finetune paper model/loss=paper &
paper=$!
wait "$scale_free" || failed+=("fine-tuning scale_free")
wait "$paper" || failed+=("fine-tuning paper")
grep -h "^===" "$OUT/scale_free.log" "$OUT/paper.log"

# every checkpoint's ablation at once (4 CPU threads each for the data); each prints its table
pids=()
names=()
for ckpt in "$OUT"/{scale_free,paper}/steps/*.ckpt; do
    [ -e "$ckpt" ] || continue
    run=$(basename "$(dirname "$(dirname "$ckpt")")")
    mkdir -p "$OUT/$run/ablation"
    json="$OUT/$run/ablation/$(basename "$ckpt" .ckpt).json"
    step 90 "ablation $run $(basename "$ckpt" .ckpt)" "$PY" -m mscvp_lit.diagnose sources --ckpt "$ckpt" \
        --device "$device" --threads 4 --json "$json" > "${json%.json}.log" 2>&1 &
    pids+=("$!")
    names+=("ablation $run $(basename "$ckpt" .ckpt)")
done
for i in "${!pids[@]}"; do
    wait "${pids[$i]}" || failed+=("${names[$i]}")
done
cat "$OUT"/{scale_free,paper}/ablation/*.log 2>/dev/null | grep -h "^===\|samples; true sources"

"$PY" scripts/ablation_table.py "scale_free=$OUT/scale_free/ablation" "paper=$OUT/paper/ablation" | tee "$OUT/table.md"
if [ "${#failed[@]}" -gt 0 ]; then
    echo "failed steps: ${failed[*]}"
    exit 1
fi
echo "all steps passed; the table is in $OUT/table.md"
