"""The architecture's rules (docs/architecture.md, "Layers") on the import graph of rgd3d_plugin/, tools/ and
dev/, and its layout against the tree; then the same checks on a small fake tree that breaks each rule once,
so that they are shown to fail."""
import subprocess
import sys

import pytest

from tests.architecture_rules import (
    DOC,
    PACKAGE,
    REPO_ROOT,
    cycle_violations,
    find_cycle,
    layout_violations,
    library_violations,
    light_import_violations,
    mirror_violations,
    missing_mirror_violations,
    narrow_import_violations,
    read_layout,
    read_light_modules,
    read_narrow_imports,
    read_room_rules,
    read_shared_modules,
    read_test_folders,
    room_of,
    room_violations,
    rooms_of_tree,
    scan,
    shared_module_violations,
    upward_allowances,
)

# ---------------------------------------------------------------------------------------------------------
# The tree against docs/architecture.md


@pytest.fixture(scope="module")
def doc_text() -> str:
    return DOC.read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def tree():
    return scan(REPO_ROOT)


def test_every_room_has_exactly_one_row(doc_text):
    rules = read_room_rules(doc_text)
    assert set(rules) == rooms_of_tree(REPO_ROOT), {
        "rooms without a row": sorted(rooms_of_tree(REPO_ROOT) - set(rules)),
        "rows without a room": sorted(set(rules) - rooms_of_tree(REPO_ROOT))}


def test_the_rules_go_down_the_layers_and_nobody_imports_testing_tools_or_dev(doc_text):
    rules = read_room_rules(doc_text)
    upward = upward_allowances(rules)
    assert not upward, f"rooms allowed to import a room of their own layer or above: {upward}"
    product = [r for r in rules.values() if r.room not in ("testing/", "dev/")]
    assert not [r.room for r in product if "testing/" in r.may_import]
    assert not [r.room for r in rules.values() if r.may_import & {"tools/", "dev/"}]


def test_the_rules_keep_deploy_free_of_mmengine(doc_text):
    assert "mmengine" in read_room_rules(doc_text)["deploy/"].never_loads
    assert {"torch", "mmengine"} <= read_light_modules(doc_text)["rgd3d_plugin"]


def test_imports_keep_the_room_rules(tree, doc_text):
    modules, found = tree
    assert len(found) > 500 and any(imp.function_level for imp in found)  # the scan reads the whole tree
    problems = room_violations(found, modules, read_room_rules(doc_text))
    assert not problems, "\n".join(problems)


def test_no_import_cycle_between_rooms(tree):
    problems = cycle_violations(tree[1], tree[0])
    assert not problems, "\n".join(problems)


def test_rooms_never_load_their_forbidden_libraries(tree, doc_text):
    modules, found = tree
    problems = library_violations(found, modules, read_room_rules(doc_text))
    assert not problems, "\n".join(problems)


@pytest.mark.slow  # a fresh interpreter that imports torch
def test_rooms_that_never_load_mmengine_import_where_it_cannot_be_imported(tree, doc_text):
    # The run-time twin of the static check above: every module of those rooms imports in a process where
    # `import mmengine` raises (as an exported package's runner does).
    modules, _ = tree
    rules = read_room_rules(doc_text)
    banned = {rule.room for rule in rules.values() if "mmengine" in rule.never_loads}
    names = sorted(name for name in modules if room_of(name, modules) in banned)
    assert any(name.startswith(f"{PACKAGE}.deploy.") for name in names), names
    code = ("import importlib, sys\n"
            "sys.modules['mmengine'] = None\n"
            f"for name in {names!r}:\n"
            "    importlib.import_module(name)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO_ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]


def test_light_modules_load_neither_torch_nor_mmengine(tree, doc_text):
    # The run-time twin of this check is tests/test_package.py::test_import_is_cheap_and_works_without_mmengine.
    modules, found = tree
    problems = light_import_violations(found, modules, read_light_modules(doc_text))
    assert not problems, "\n".join(problems)


def test_narrow_imports_go_only_through_their_modules(tree, doc_text):
    modules, found = tree
    rows = read_narrow_imports(doc_text)
    assert {(row.importing, row.imported) for row in rows} >= {("evaluation/", "datasets/"), ("models/*/", "models/*/")}
    problems = narrow_import_violations(found, modules, rows)
    assert not problems, "\n".join(problems)


def test_shared_modules_are_imported_where_the_doc_says(tree, doc_text):
    modules, found = tree
    rows = read_shared_modules(doc_text)
    assert any(row.module == "datasets/kitti_io.py" for row in rows)
    problems = shared_module_violations(found, modules, rows)
    assert not problems, "\n".join(problems)


def test_the_layout_names_every_module(doc_text):
    problems = layout_violations(REPO_ROOT, read_layout(doc_text))
    assert not problems, "\n".join(problems)


def test_the_tests_mirror_the_package(doc_text):
    problems = mirror_violations(REPO_ROOT, read_test_folders(doc_text)) + missing_mirror_violations(REPO_ROOT)
    assert not problems, "\n".join(problems)


# ---------------------------------------------------------------------------------------------------------
# The checks can fail: a small fake tree that breaks each rule once

FAKE_DOC = """
<!-- import-rules -->
| layer | room | may import | never loads |
| --- | --- | --- | --- |
| 1 | `__init__.py` | `runtime/` | |
| 0 | `runtime/` | — | |
| 1 | `ops/` | `runtime/` | mmengine |
| 2 | `models/` | `ops/`, `runtime/` | |
| 2 | `deploy/` | `ops/` | mmengine |
| 2 | `testing/` | `ops/` | |
| 3 | `tools/` | `models/`, `ops/` | |
| 3 | `dev/` | `models/`, `testing/` | |

<!-- import-light -->
| module | importing it never loads |
| --- | --- |
| `rgd3d_plugin` | torch, mmengine |

<!-- layout -->
```text
rgd3d_plugin/          the package
  __init__.py          the post-import hook
  ops/                 ops
    kernels.py, gone.py  two modules, one of them removed
  runtime/, models/    the bottom room and the models
```
"""

FAKE_FILES = {
    "rgd3d_plugin/__init__.py": "from rgd3d_plugin.runtime import hooks\n",
    "rgd3d_plugin/runtime/__init__.py": "",
    "rgd3d_plugin/runtime/hooks.py": "import os\n\ndef later():\n    import torch\n",
    "rgd3d_plugin/ops/__init__.py": "from .kernels import splat\n",
    "rgd3d_plugin/ops/kernels.py": "import torch\n\n\ndef splat():\n    from rgd3d_plugin.models import net\n",
    "rgd3d_plugin/ops/_private.py": "",
    "rgd3d_plugin/models/__init__.py": "",
    "rgd3d_plugin/models/net.py": ("import mmengine\nfrom rgd3d_plugin.ops import _private\n"
                                   "import rgd3d_plugin.testing\n"),
    "rgd3d_plugin/deploy/__init__.py": "from rgd3d_plugin.ops import splat\n",
    "rgd3d_plugin/deploy/runner.py": "import tools.train\n\n\ndef run():\n    from rgd3d_plugin.models.net import x\n",
    "rgd3d_plugin/testing/__init__.py": "",
    "rgd3d_plugin/.mim/configs/base.py": "import rgd3d_plugin.testing\n",  # a hidden folder: no module
    "tools/train.py": "from rgd3d_plugin.models import net\n",
    "dev/benchlib.py": "",
    "dev/bench.py": "import benchlib\nfrom rgd3d_plugin.testing import x\n",
}


@pytest.fixture
def fake_tree(tmp_path):
    for name, text in FAKE_FILES.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    return tmp_path


def test_each_broken_rule_is_reported_by_file_and_line(fake_tree):
    modules, found = scan(fake_tree)
    rules = read_room_rules(FAKE_DOC)
    assert room_violations(found, modules, rules) == [
        "rgd3d_plugin/deploy/runner.py:1 (module-level) imports tools.train: deploy/ may not import tools/",
        "rgd3d_plugin/deploy/runner.py:5 (function-level) imports rgd3d_plugin.models.net: "
        "deploy/ may not import models/",
        "rgd3d_plugin/models/net.py:2 (module-level) imports rgd3d_plugin.ops._private: "
        "a private module of another room",
        "rgd3d_plugin/models/net.py:3 (module-level) imports rgd3d_plugin.testing: models/ may not import testing/",
        "rgd3d_plugin/ops/kernels.py:5 (function-level) imports rgd3d_plugin.models.net: ops/ may not import models/",
    ]
    # models/ -> ops/ (net.py:2) and ops/ -> models/ (kernels.py:5) close a cycle.
    assert cycle_violations(found, modules) == [
        "an import cycle between rooms: models/ -> ops/ at rgd3d_plugin/models/net.py:2 (module-level) imports "
        "rgd3d_plugin.ops._private; ops/ -> models/ at rgd3d_plugin/ops/kernels.py:5 (function-level) imports "
        "rgd3d_plugin.models.net"]


def test_a_forbidden_library_is_reported_with_its_chain(fake_tree):
    modules, found = scan(fake_tree)
    problems = library_violations(found, modules, read_room_rules(FAKE_DOC))
    # Both rooms reach mmengine through a function-level import of their own; ops/ kernels.py's function-level
    # import is not followed from deploy/, which imports ops/ only at module level.
    assert problems == [
        "ops/ must not load mmengine: rgd3d_plugin/ops/kernels.py:5 (function-level) imports "
        "rgd3d_plugin.models.net -> rgd3d_plugin/models/net.py:1 (module-level) imports mmengine",
        "deploy/ must not load mmengine: rgd3d_plugin/deploy/runner.py:5 (function-level) imports "
        "rgd3d_plugin.models.net -> rgd3d_plugin/models/net.py:1 (module-level) imports mmengine"]


def test_a_light_module_that_loads_torch_is_reported(fake_tree):
    modules, found = scan(fake_tree)
    # The root imports runtime.hooks, whose torch import is function-level: fine. Make it module-level.
    assert light_import_violations(found, modules, read_light_modules(FAKE_DOC)) == []
    (fake_tree / "rgd3d_plugin/runtime/hooks.py").write_text("import os\nimport torch.nn\n")
    modules, found = scan(fake_tree)
    assert light_import_violations(found, modules, read_light_modules(FAKE_DOC)) == [
        "import rgd3d_plugin must not load mmengine/torch: rgd3d_plugin/__init__.py:1 (module-level) imports "
        "rgd3d_plugin.runtime.hooks -> rgd3d_plugin/runtime/hooks.py:2 (module-level) imports torch.nn"]


def test_an_import_around_a_narrow_passage_is_reported(fake_tree):
    # models/heads/ may take from the other subpackages of models/ only what models/layers/ holds (models/net.py,
    # a module beside them, is outside the rule); deploy/ only ops/kernels.py of ops/ (its __init__ imports `splat`
    # from the package ops instead).
    for name, text in {"rgd3d_plugin/models/layers/__init__.py": "",
                       "rgd3d_plugin/models/backbones/__init__.py": "",
                       "rgd3d_plugin/models/heads/__init__.py": ("from rgd3d_plugin.models.layers import conv\n"
                                                                 "from rgd3d_plugin.models.backbones import second\n"
                                                                 "from rgd3d_plugin.models import net\n"
                                                                 "from . import inner\n"),
                       "rgd3d_plugin/models/heads/inner.py": ""}.items():
        (fake_tree / name).parent.mkdir(parents=True, exist_ok=True)
        (fake_tree / name).write_text(text)
    doc = ("<!-- narrow-imports -->\n| importing | imported | only through |\n| --- | --- | --- |\n"
           "| `models/*/` | `models/*/` | `models/layers/` (what the parts share) |\n"
           "| `deploy/` | `ops/` | `ops/kernels.py` |\n| `ops/` | `runtime/` | `runtime/gone.py` |\n")
    modules, found = scan(fake_tree)
    assert narrow_import_violations(found, modules, read_narrow_imports(doc)) == [
        "the narrow-imports table names runtime/gone.py, which is not a module of the tree",
        "rgd3d_plugin/deploy/__init__.py:1 (module-level) imports rgd3d_plugin.ops: deploy/ imports ops/ only "
        "through ops/kernels.py",
        "rgd3d_plugin/models/heads/__init__.py:2 (module-level) imports rgd3d_plugin.models.backbones: models/*/ "
        "imports models/*/ only through models/layers/",
    ]


def test_a_shared_module_that_an_importer_does_not_import_is_reported(fake_tree):
    doc = ("<!-- shared-modules -->\n| module | imported by |\n| --- | --- |\n"
           "| `ops/kernels.py` | `ops/` (its package), `models/net.py`, `deploy/` |\n"
           "| `runtime/hooks.py` | `__init__.py`, `ops/gone.py` |\n")
    modules, found = scan(fake_tree)
    # ops/__init__ imports .kernels, deploy/ reaches only the package ops (`from rgd3d_plugin.ops import splat`),
    # models/net.py imports ops._private; the package's __init__.py imports runtime.hooks.
    assert shared_module_violations(found, modules, read_shared_modules(doc)) == [
        "the shared-modules table says deploy/ imports ops/kernels.py; it does not",
        "the shared-modules table says models/net.py imports ops/kernels.py; it does not",
        "the shared-modules table names ops/gone.py, which is not a module of the tree",
        "the shared-modules table says ops/gone.py imports runtime/hooks.py; it does not",
    ]


def test_scripts_imported_by_bare_name_belong_to_their_room(fake_tree):
    modules, found = scan(fake_tree)
    bench = [imp for imp in found if imp.source == "dev.bench"]
    assert [(imp.target, room_of(imp.target, modules)) for imp in bench] == [
        ("dev.benchlib", "dev/"), ("rgd3d_plugin.testing", "testing/")]


def test_the_layout_check_names_missing_and_stale_modules(fake_tree):
    assert layout_violations(fake_tree, read_layout(FAKE_DOC)) == [
        "the layout of docs/architecture.md leaves out rgd3d_plugin/deploy/",
        "the layout of docs/architecture.md leaves out rgd3d_plugin/deploy/runner.py",
        "the layout of docs/architecture.md leaves out rgd3d_plugin/models/net.py",
        "the layout of docs/architecture.md leaves out rgd3d_plugin/ops/_private.py",
        "the layout of docs/architecture.md leaves out rgd3d_plugin/runtime/hooks.py",
        "the layout of docs/architecture.md leaves out rgd3d_plugin/testing/",
        "the layout of docs/architecture.md names rgd3d_plugin/ops/gone.py, which does not exist",
    ]


def test_the_mirror_check_names_stray_test_folders_and_missing_extras(fake_tree):
    for folder in ("tests/ops", "tests/ops/kernels", "tests/toy", "tests/misc"):
        (fake_tree / folder).mkdir(parents=True)
    extras = read_test_folders("<!-- test-folders -->\n```text\ntests/<room>/  the mirror\ntests/toy/  a toy\n"
                               "tests/gone/  removed\n```\n")
    assert extras == {"toy", "gone"}
    assert mirror_violations(fake_tree, extras) == [
        "tests/misc/ mirrors no package of rgd3d_plugin/ and is not named after <!-- test-folders --> in "
        "docs/architecture.md",
        "tests/ops/kernels/ mirrors no package of rgd3d_plugin/ and is not named after <!-- test-folders --> in "
        "docs/architecture.md",
        "docs/architecture.md names tests/gone/, which does not exist",
    ]


def test_the_mirror_check_names_packages_without_tests(fake_tree):
    # The fake packages: runtime/, ops/, models/, deploy/, testing/, and models/heads/ here; .mim/ is hidden.
    for name in ("rgd3d_plugin/models/heads/__init__.py", "rgd3d_plugin/.mim/__init__.py", "tests/ops/test_kernels.py",
                 "tests/models/test_net.py", "tests/deploy/helpers.py", "tests/testing/inner/test_fixture.py"):
        (fake_tree / name).parent.mkdir(parents=True, exist_ok=True)
        (fake_tree / name).write_text("")
    (fake_tree / "tests/runtime").mkdir()
    assert missing_mirror_violations(fake_tree) == [
        "rgd3d_plugin/deploy/ has no tests: tests/deploy/ holds no test_*.py file",
        "rgd3d_plugin/models/heads/ has no tests: tests/models/heads/ holds no test_*.py file",
        "rgd3d_plugin/runtime/ has no tests: tests/runtime/ holds no test_*.py file",
    ]


def test_a_room_allowed_to_import_its_own_layer_or_above_is_reported():
    rules = read_room_rules(FAKE_DOC)
    assert upward_allowances(rules) == []
    assert find_cycle({rule.room: rule.may_import for rule in rules.values()}) is None
    doc = FAKE_DOC.replace("| 1 | `ops/` | `runtime/` | mmengine |",
                           "| 1 | `ops/` | `runtime/`, `models/` | mmengine |")
    assert upward_allowances(read_room_rules(doc)) == [("ops/", "models/")]
    assert find_cycle({rule.room: rule.may_import for rule in read_room_rules(doc).values()}) == [
        "ops/", "models/", "ops/"]


def test_a_rules_table_that_names_an_unknown_room_is_an_error():
    doc = ("<!-- import-rules -->\n| layer | room | may import | never loads |\n| --- | --- | --- | --- |\n"
           "| 1 | `ops/` | `nowhere/` | |\n")
    with pytest.raises(ValueError, match=r"no row for: \['nowhere/'\]"):
        read_room_rules(doc)
