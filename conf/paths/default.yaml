# Where things live. Every output goes under the run's output dir.
root_dir: ${oc.env:MSCVP_ROOT,.}
# generated synthetic scenes are cached here (deterministic per seed)
cache_dir: ${oc.env:MSCVP_CACHE,${oc.env:HOME,.}/.cache/mscvp_lit}
output_dir: ${hydra:runtime.output_dir}
