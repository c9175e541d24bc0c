"""load_script: a script imported as a module, its `__main__` block not run."""
import pytest

from rgd3d_plugin.testing.scripts import load_script

SCRIPT = """
import sys

TWICE = [2 * n for n in range(3)]


def main():
    return 7


if __name__ == "__main__":
    sys.exit(main())
"""


def test_a_script_runs_once_as_a_module_without_its_main_block(tmp_path):
    path = tmp_path / "tool.py"
    path.write_text(SCRIPT)
    module = load_script(path)
    assert module.__name__ == "tool" and module.__file__ == str(path)
    assert module.TWICE == [0, 2, 4] and module.main() == 7  # sys.exit(7) would have raised SystemExit
    assert load_script(str(path), name="other").__name__ == "other"


def test_a_missing_script_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"script not found: .*absent\.py"):
        load_script(tmp_path / "absent.py")
