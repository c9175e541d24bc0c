"""A toy run on the project runtime (toy_runtime.py, built from components.py), for the engine and tools tests."""
import pathlib

TOY_RUNTIME_CONFIG = pathlib.Path(__file__).resolve().parent / "toy_runtime.py"
