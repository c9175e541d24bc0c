"""The project Runner and what only it uses: crash-safe checkpoint files and CPU (gloo) distributed set-up."""
from rgd3d_plugin.engine.runner.rgd3d_runner import RGD3DRunner

__all__ = ["RGD3DRunner"]
