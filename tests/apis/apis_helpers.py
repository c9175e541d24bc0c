"""Paths shared by the inference API tests."""
import pathlib

REPO = pathlib.Path(__file__).resolve().parents[2]
DEMO_CONFIG = REPO / "configs" / "demo" / "rgd3d_demo.py"
