"""What the packaging tests' fresh interpreters print, read back: the `RESULT <json>` line, and a config without
the `_scope_` that mmengine writes into a `package::` base."""
import json


def result_line(stdout: str) -> dict:
    """The JSON of the last line `RESULT <json>` of a probe's output."""
    line = [ln for ln in stdout.splitlines() if ln.startswith("RESULT ")][-1]
    return json.loads(line[len("RESULT "):])


def without_scope(value):
    """The config without the `_scope_` mmengine writes into every typed dict of a `package::` base."""
    if isinstance(value, dict):
        return {k: without_scope(v) for k, v in value.items() if k != "_scope_"}
    if isinstance(value, list):
        return [without_scope(v) for v in value]
    return value
