"""Paths shared by the inference API tests."""
from tests import REPO_ROOT

DEMO_CONFIG = REPO_ROOT / "configs" / "demo" / "rgd3d_demo.py"
