#!/usr/bin/env bash
# GPU checks, for a machine with one CUDA device (about 8 minutes at most):
#   1. the GPU-marked tests (pytest -m gpu),
#   2. the app on synthetic data for a few steps with bf16-mixed and 16-mixed precision,
#   3. the CUDA benchmarks (forward records including 1600x1184, feature extractor, training step,
#      fusion) into bench/results_gpu.json.
# Every step runs under `timeout`; a failing or timed-out step is reported and the next one still runs.
# Exit status: 0 all steps passed, 1 some step failed, 2 no CUDA device.
# Usage: scripts/gpu_check.sh            (PY=/path/to/python to use another interpreter)
set -uo pipefail
cd "$(dirname "$0")/.."
PY="${PY:-.venv/bin/python}"
export WANDB_MODE="${WANDB_MODE:-offline}"
OUT_DIR="outputs/gpu_check"
mkdir -p bench "$OUT_DIR"

source scripts/steps.sh

if ! "$PY" -c "import sys, torch; sys.exit(0 if torch.cuda.is_available() else 1)"; then
    echo "no CUDA device visible to torch ($("$PY" -c 'import torch; print(torch.__version__)'))" >&2
    exit 2
fi
"$PY" -c "import torch; print('torch', torch.__version__, 'on', torch.cuda.get_device_name())"

step 90 "pytest -m gpu" "$PY" -m pytest -q -m gpu
for precision in bf16-mixed 16-mixed; do
    step 75 "app ${precision}" "$PY" -m mscvp_lit debug=smoke trainer.accelerator=gpu \
        "trainer.precision=${precision}" "hydra.run.dir=${OUT_DIR}/${precision}"
done
step 210 "bench --device cuda" "$PY" -m bench --device cuda --repeat 3 --timeout 150 \
    --out bench/results_gpu.json --only forward_,feature_,train_step_,fusion_

if [ "${#failed[@]}" -gt 0 ]; then
    echo "failed steps: ${failed[*]}"
    exit 1
fi
echo "all GPU checks passed; benchmark records in bench/results_gpu.json"
