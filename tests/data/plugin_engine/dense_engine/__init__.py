"""A dense-matrix engine for denoc-bench (a test plug-in)."""
