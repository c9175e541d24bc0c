"""Test fixtures that ship with the package: used by the tests and the evaluator's benchmark, not by the product.

- `synthetic_annos.make_synthetic_annos`: random VoD-like KITTI ground truth and detections.
- `vod_devkit.run_vod_devkit`: runs the View-of-Delft devkit, installed in an environment of its own
  (`tools/setup_devkit_env.sh`), on KITTI folders.
- `scripts.load_script`: a command-line script of tools/ or dev/ imported as a module.

The suite's pytest hooks (the RGD3D_NO_SKIP=1 skip policy) live under tests/, not here: only tests use them.
"""
