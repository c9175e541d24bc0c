"""The test suite, a package so that its helpers import by their full name (pytest runs in importlib mode)."""
import pathlib

REPO_ROOT = pathlib.Path(__file__).resolve().parents[1]
