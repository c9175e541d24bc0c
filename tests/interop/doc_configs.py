"""The config snippets of a Markdown page, each with the marker that says where a test builds it.

A ```python block is a config snippet when the line just before its fence is a marker comment
`<!-- config-test: TARGET -->` (invisible on the rendered page, so the snippet reads exactly as a user copies
it). TARGET says what the snippet builds against:
- `mmdet3d`: a whole config file on top of mmdet3d's shipped configs (`_base_ = ['mmdet3d::...']`), built in
  the mmdet3d environment (tests/interop);
- `installed`: a config outside this repository on top of the installed package's configs
  (`_base_ = ['rgd3d_plugin::...']`), built from a wheel install (tests/packaging);
- `configs/<dir>/<name>.py`: a file at that path of this repository's configs/ (relative `_base_`), built in
  any environment (tests/interop).
The same idea as .ci/doc_commands.py, which runs a page's commands marked `# CI`.
"""
import pathlib
import re
from typing import List, NamedTuple

MARKER = re.compile(r"^<!--\s*config-test:\s*(\S+)\s*-->\s*$")


class Snippet(NamedTuple):
    target: str  # 'mmdet3d', 'installed' or 'configs/<dir>/<name>.py'
    text: str  # the block's content, verbatim
    line: int  # 1-based line of the fence, for messages


def config_snippets(markdown_path: pathlib.Path) -> List[Snippet]:
    """Every marked ```python block of the page, in order. A marker not followed by a ```python fence, or a
    block left open, raises ValueError naming the line."""
    lines = pathlib.Path(markdown_path).read_text(encoding="utf-8").splitlines()
    snippets = []
    i = 0
    while i < len(lines):
        match = MARKER.match(lines[i])
        if not match:
            i += 1
            continue
        fence = i + 1
        if fence >= len(lines) or lines[fence].strip() != "```python":
            raise ValueError(f"{markdown_path}:{i + 1}: a config-test marker must be followed by a ```python block")
        end = next((j for j in range(fence + 1, len(lines)) if lines[j].strip() == "```"), None)
        if end is None:
            raise ValueError(f"{markdown_path}:{fence + 1}: the ```python block is never closed")
        snippets.append(Snippet(match.group(1), "\n".join(lines[fence + 1:end]) + "\n", fence + 1))
        i = end + 1
    return snippets


def python_blocks(markdown_path: pathlib.Path) -> int:
    """How many ```python blocks the page has (each must be a marked snippet)."""
    return sum(line.strip() == "```python" for line in pathlib.Path(markdown_path).read_text("utf-8").splitlines())
