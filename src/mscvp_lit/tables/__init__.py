"""Paper tables: the published numbers and a collector that fills them from a sweep's runs.

``python -m mscvp_lit.tables collect SWEEP_DIR [--table table3]``
"""
