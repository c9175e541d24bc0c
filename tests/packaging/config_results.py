"""What the packaging tests' fresh interpreters print, read back: the `RESULT <json>` line, a config without
the `_scope_` that mmengine writes into a `package::` base, and the modules the start-up hook loads."""
import json

# Loaded by path at start-up (rgd3d_plugin/integration/startup_hook.py): module name -> file of the package.
HOOK_FILES = {"config_provider": "config_provider.py", "config_table": "integration/config_table.py",
              "import_hooks": "runtime/import_hooks.py", "startup_hook": "integration/startup_hook.py",
              "switches": "integration/switches.py"}
HOOK_MODULES = ["rgd3d_plugin_startup"] + [f"rgd3d_plugin_startup.{name}" for name in sorted(HOOK_FILES)]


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
