"""Prints, as one bash script, the commands of a Markdown file that are marked to run in CI.

A logical command (lines joined at a trailing backslash) inside a ```bash block runs when it ends with
the marker comment `# CI`; variable assignments (`NAME=...`) of those blocks run too, so later commands
can use them. Keeps the documentation's commands exercised: `python .ci/doc_commands.py FILE | bash`. The trace
of each command starts with the seconds since the script started.

`--beside TEXT` (repeatable) runs each marked command that contains TEXT in the background, beside the others,
from the earliest point where it can: right after the last assignment above it on the page. Its output is
printed when it ends, after the others, and the script fails if it failed. For a command that mostly waits on
one core (a compile) and depends on nothing the commands between would write.
"""
import argparse
import re

MARKER = "# CI"
ASSIGNMENT = re.compile(r"^[A-Z_][A-Z0-9_]*=(\$\([^)]*\)|\S+)\s*(#.*)?$")  # a bare NAME=value line


def logical_commands(markdown: str):
    """Yields the logical commands of every ```bash block, continuation lines joined."""
    in_block, pending = False, ""
    for line in markdown.splitlines():
        if line.startswith("```"):
            in_block = line.strip() == "```bash" if not in_block else False
            continue
        if not in_block:
            continue
        if line.rstrip().endswith("\\") and MARKER not in line:
            pending += line.rstrip()[:-1] + " "
            continue
        yield (pending + line).strip()
        pending = ""


def _background(command: str, index: int) -> list:
    """Lines that start `command` in the background, its output in a log of its own (the command on a line of its
    own: its trailing comment ends there)."""
    log = f"$BESIDE_DIR/{index}.log"
    return ["(", command, f") > {log} 2>&1 &", f"BESIDE_PIDS+=($!); BESIDE_LOGS+=({log})"]


def ci_script(markdown: str, beside=()) -> str:
    """The bash script of the page's CI commands (see the module docstring).

    Args:
        markdown: the page.
        beside: substrings; a marked command holding one runs in the background.

    Returns:
        The script, one command per line.
    """
    lines, after_last_assignment = [], 0
    background = 0
    for command in logical_commands(markdown):
        if ASSIGNMENT.match(command):
            lines.append(command)
            after_last_assignment = len(lines)
        elif command.endswith(MARKER):
            if any(text in command for text in beside):
                background += 1
                block = _background(command, background)
                lines[after_last_assignment:after_last_assignment] = block
                after_last_assignment += len(block)
            else:
                lines.append(command)
    head = ["set -euxo pipefail", "PS4='+ [${SECONDS} s] '"]  # each traced command with the seconds since the start
    if background:
        head += ['BESIDE_DIR="$(mktemp -d)"', "BESIDE_PIDS=()", "BESIDE_LOGS=()",
                 # A failed command ends the script: the background ones end with it.
                 """trap 'kill ${BESIDE_PIDS[@]+"${BESIDE_PIDS[@]}"} 2>/dev/null || true' EXIT"""]
        # Each background command's exit status fails the script (set -e) after its log is shown.
        lines += ['for i in "${!BESIDE_PIDS[@]}"; do',
                  '  rc=0; wait "${BESIDE_PIDS[$i]}" || rc=$?',
                  '  cat "${BESIDE_LOGS[$i]}"',
                  '  [ "$rc" -eq 0 ] || { echo "beside: ${BESIDE_LOGS[$i]} failed with exit code $rc"; exit "$rc"; }',
                  "done"]
    return "\n".join(head + lines) + "\n"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("page", help="the Markdown file")
    parser.add_argument("--beside", action="append", default=[], metavar="TEXT",
                        help="run the marked commands holding TEXT in the background, beside the others")
    args = parser.parse_args(argv)
    with open(args.page, encoding="utf-8") as f:
        print(ci_script(f.read(), args.beside), end="")


if __name__ == "__main__":
    main()
