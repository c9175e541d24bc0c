"""Test fixtures that ship with the package: used by the tests and the evaluator's benchmark, not by the product.

- `synthetic_annos.make_synthetic_annos`: random VoD-like KITTI ground truth and detections.
- `vod_devkit.run_vod_devkit`: runs the View-of-Delft devkit, installed in an environment of its own
  (`tools/setup_devkit_env.sh`), on KITTI folders.
- `scripts.load_script`: a command-line script of tools/ or dev/ imported as a module.
- `no_skip.pytest_runtest_makereport`: the RGD3D_NO_SKIP=1 hook that turns skips into failures (CI).
"""
