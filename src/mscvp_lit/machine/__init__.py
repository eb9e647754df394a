"""The machine the code runs on: what its processors do natively (``hardware``) and process-level time and
peak memory (``runtime``)."""
