# Sourced by the scripts/gpu_*.sh scripts: `step SECONDS NAME COMMAND...` runs COMMAND under `timeout`,
# reports ok / FAILED / TIMED OUT with its time, appends NAME to the array `failed` when it fails and
# returns COMMAND's status (a step run in the background with `&`: check `wait PID` instead of `failed`).
failed=()
step() {
    local limit="$1" name="$2"
    shift 2
    echo "=== ${name} (limit ${limit} s): $*"
    local start=$SECONDS
    timeout --signal=TERM --kill-after=15 "$limit" "$@"
    local rc=$?
    if [ "$rc" -eq 0 ]; then
        echo "=== ${name}: ok in $((SECONDS - start)) s"
    else
        [ "$rc" -eq 124 ] && echo "=== ${name}: TIMED OUT after ${limit} s" || echo "=== ${name}: FAILED (exit ${rc})"
        failed+=("$name")
    fi
    return "$rc"
}
