"""Diagnostics of a trained network: per-stage statistics and the source-view ablation
(``python -m mscvp_lit.diagnose sources --ckpt RUN/checkpoints/last.ckpt data=...``)."""
