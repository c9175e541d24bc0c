"""Deployment: an exported detector package (`tools/export.py`) and its runner.

Imports only torch and the op library, so that `rgd3d_plugin.deploy.load` runs where mmengine is absent.
"""
from .runner import DetectorRunner, load

__all__ = ["DetectorRunner", "load"]
