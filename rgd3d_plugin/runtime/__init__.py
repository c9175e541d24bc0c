"""The bottom layer: helpers every room, tool and test may use, importing nothing of the project.

`threads` (the OpenMP thread policy), `shared_data` (the real sample folder), `import_hooks` (a post-import
hook), `atomic_write` (replace a file whole or not at all), `output_record` (what a tool writes and has
saved, for a full disk's message) and `work_dir_hold` (one run per work dir) import neither torch nor
mmengine, so the tools can use them before torch is loaded; `checkpoint_loading` (the safe checkpoint loader)
and `checkpoint_fit` (a checkpoint must fill its model) need both.
This package imports nothing at import time.
"""
