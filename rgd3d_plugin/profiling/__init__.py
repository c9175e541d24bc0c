"""Timing and convolution profiling of a detector (tools/benchmark.py, dev/). Needs torch only, never mmengine,
so the dev scripts and the GPU check run where mmengine is missing."""
