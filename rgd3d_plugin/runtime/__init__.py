"""The bottom layer: helpers every room, tool and test may use, importing nothing of the project.

`threads` (the OpenMP thread policy), `shared_data` (the real sample folder), `import_hooks` (a post-import
hook) and `atomic_write` (replace a file whole or not at all) import neither torch nor mmengine, so the
tools can use them before torch is loaded; `checkpoint_loading` (the safe checkpoint loader) needs both.
This package imports nothing at import time.
"""
