""".ci/doc_commands.py: the marked commands of a page as a bash script; `--beside` runs some in the background."""
import subprocess
import textwrap

from rgd3d_plugin.testing.scripts import load_script
from tests import REPO_ROOT

_TOOL = load_script(REPO_ROOT / ".ci" / "doc_commands.py", "doc_commands")

# Each command appends to $LOG, so the order in which they ran is read back.
PAGE = textwrap.dedent("""\
    Some text, then commands; only those marked run.
    ```bash
    A=first
    echo "$A" >> "$LOG"   # CI
    echo never >> "$LOG"
    B=second   # an assignment
    sleep 1; echo "beside $B" >> "$LOG"   # CI
    echo \\
        third >> "$LOG"   # CI
    ```
    ```python
    print("not bash")  # CI
    ```
    """)


def _run(script: str, tmp_path):
    log = tmp_path / "order.log"
    proc = subprocess.run(["bash", "-c", script], env={"LOG": str(log), "PATH": "/usr/bin:/bin"},
                          capture_output=True, text=True, timeout=60)
    return proc, log.read_text().splitlines() if log.exists() else []


def test_marked_commands_and_assignments_run_in_page_order(tmp_path):
    proc, order = _run(_TOOL.ci_script(PAGE), tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert order == ["first", "beside second", "third"]


def test_a_beside_command_starts_after_its_assignments_and_ends_after_the_others(tmp_path):
    script = _TOOL.ci_script(PAGE, beside=["beside"])
    lines = script.splitlines()
    # Hoisted to just after B=..., the last assignment above it: before the commands that follow.
    third = next(i for i, line in enumerate(lines) if "third" in line)
    assert lines.index("B=second   # an assignment") < lines.index("(") < third
    proc, order = _run(script, tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert order == ["first", "third", "beside second"]  # it sleeps while `third` runs


def test_a_failed_beside_command_fails_the_script_and_shows_its_output(tmp_path):
    page = PAGE.replace('sleep 1; echo "beside $B"', 'echo "beside output"; exit 3; echo "beside $B"')
    proc, order = _run(_TOOL.ci_script(page, beside=["beside"]), tmp_path)
    assert proc.returncode == 3
    assert order == ["first", "third"]
    assert "beside output" in proc.stdout and "failed with exit code 3" in proc.stdout
