"""Helpers shared by the package, the tools and the tests: the shared data folder, the OpenMP thread
policy, safe checkpoint loading and a post-import hook.

This package imports nothing itself; `threads`, `shared_data` and `import_hooks` import neither torch
nor mmengine, so the tools can use them before torch is loaded.
"""
