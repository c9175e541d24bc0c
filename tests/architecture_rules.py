"""Reads the architecture's rules and layout from docs/architecture.md, the tree's imports with `ast`, and
checks one against the other (tests/test_architecture.py runs the checks).

docs/architecture.md is the one place the rules and the layout are written: the table after the
marker `<!-- import-rules -->` (which rooms each room may import, and which libraries a room never loads),
the table after `<!-- import-light -->` (modules whose import never loads the libraries of their row), the table
after `<!-- narrow-imports -->` (what a room imports of another only through given modules), the table after
`<!-- shared-modules -->` (modules that the places named in their row import), the ```text block
after `<!-- layout -->` (every package and module of `rgd3d_plugin/`), and the folders of tests/ that mirror no
package, after `<!-- test-folders -->`. Imports are read with
`ast` from rgd3d_plugin/, tools/ and dev/: module-level and function-level imports both count, and every
violation is reported with its file, line and level.
"""
import ast
import dataclasses
import pathlib
import re
import sys
from typing import Dict, Iterable, List, Optional, Sequence, Set, Tuple

from tests import REPO_ROOT

DOC = REPO_ROOT / "docs" / "architecture.md"
PACKAGE = "rgd3d_plugin"
ROOT_ROOM = "__init__.py"  # the package's own __init__.py is a room of its own
SCRIPT_ROOMS = ("tools", "dev")  # folders of scripts beside the package, never imported by it
NOTHING = "—"
LAYOUT_NAME = r"(?:(?:[\w.-]+/)+|[\w.-]+\.\w+)"  # a folder `a/` or `a/b/`, or a file `name.ext`


@dataclasses.dataclass(frozen=True)
class Import:
    """One import statement's target, as written in a source file.

    Attributes:
        path: the importing file, relative to the repository root.
        line: its line number.
        source: the importing module's dotted name (for a script, `tools.train`).
        target: the imported module's dotted name (a relative import resolved; for `from m import name`,
            `m.name` when that is a module of the tree, else `m`).
        function_level: True when the statement is inside a function (it runs when the function is called).
    """
    path: str
    line: int
    source: str
    target: str
    function_level: bool

    def where(self) -> str:
        level = "function-level" if self.function_level else "module-level"
        return f"{self.path}:{self.line} ({level}) imports {self.target}"


@dataclasses.dataclass(frozen=True)
class RoomRule:
    """One row of the import-rules table.

    Attributes:
        layer: the room's layer; a room imports only rooms of lower layers.
        room: `ops/` for a package, `registry.py` for a module, `__init__.py` for the package's own.
        may_import: the other rooms its modules may import.
        never_loads: libraries (top-level names) that its code, and what that code imports, never imports.
    """
    layer: int
    room: str
    may_import: frozenset
    never_loads: frozenset


@dataclasses.dataclass(frozen=True)
class NarrowImport:
    """One row of the narrow-imports table: what one room (or each part of a room) imports of another only.

    Attributes:
        importing: the importing room as the doc writes it: `evaluation/`, or `models/*/` for each subpackage
            of models/.
        imported: the imported room, written the same way (`models/*/`: any part other than the importer's).
        only: the modules those imports may target, as the doc writes them (`datasets/kitti_io.py`,
            `models/layers/` for that package and its modules).
    """
    importing: str
    imported: str
    only: Tuple[str, ...]


@dataclasses.dataclass(frozen=True)
class SharedModule:
    """One row of the shared-modules table: a module that each of the named places imports.

    Attributes:
        module: the shared module as the doc writes it (`ops/bev_gaussian_projection.py`).
        importers: the modules or rooms (`evaluation/folders.py`, `deploy/`) each of which imports it.
    """
    module: str
    importers: Tuple[str, ...]


# ---------------------------------------------------------------------------------------------------------
# Reading the tree


def python_files(folder: pathlib.Path) -> List[pathlib.Path]:
    """The .py files under a folder, leaving out hidden folders (`rgd3d_plugin/.mim/configs` links to the
    configs, which are no modules) and `__pycache__`."""
    return sorted(path for path in folder.rglob("*.py")
                  if not any(part.startswith(".") or part == "__pycache__"
                             for part in path.relative_to(folder).parts[:-1]))


def module_files(repo_root: pathlib.Path) -> Dict[str, pathlib.Path]:
    """Every Python module of the package and of the script folders, by dotted name (a package by its name)."""
    modules = {}
    for top in (PACKAGE,) + SCRIPT_ROOMS:
        for path in python_files(repo_root / top):
            parts = list(path.relative_to(repo_root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            modules[".".join(parts)] = path
    return modules


def script_names(modules: Dict[str, pathlib.Path]) -> Dict[str, str]:
    """Scripts imported by their bare name (a script's own folder is on sys.path when it runs, so
    dev/benchmark_eval.py imports `benchlib`): that name -> `folder.name`."""
    bare = {}
    for name in modules:
        folder, _, stem = name.partition(".")
        if folder in SCRIPT_ROOMS and stem and stem not in sys.stdlib_module_names:
            bare[stem] = name
    return bare


def _resolve(node: ast.ImportFrom, source: str, is_package: bool, modules: Dict[str, pathlib.Path]) -> List[str]:
    """The modules a `from ... import ...` names: `m.name` for each name that is a module of the tree, and `m`
    itself when some name is not (an attribute of `m`); a relative `m` is resolved against `source`."""
    if node.level:
        base = source.split(".") if is_package else source.split(".")[:-1]
        base = base[:len(base) - node.level + 1]
        module = ".".join(base + ([node.module] if node.module else []))
    else:
        module = node.module
    targets = [f"{module}.{alias.name}" for alias in node.names if f"{module}.{alias.name}" in modules]
    return targets if len(targets) == len(node.names) else targets + [module]


def imports_of(path: pathlib.Path, repo_root: pathlib.Path, modules: Dict[str, pathlib.Path]) -> List[Import]:
    """Every import statement of one file, module-level and function-level, relative imports resolved."""
    rel = path.relative_to(repo_root)
    parts = list(rel.with_suffix("").parts)
    is_package = parts[-1] == "__init__"
    source = ".".join(parts[:-1] if is_package else parts)
    bare = script_names(modules)
    found = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Import):
                targets = [alias.name for alias in child.names]
            elif isinstance(child, ast.ImportFrom):
                targets = _resolve(child, source, is_package, modules)
            else:
                visit(child, in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)))
                continue
            for target in targets:
                head, _, rest = target.partition(".")
                if head in bare:
                    target = bare[head] + ("." + rest if rest else "")
                found.append(Import(rel.as_posix(), child.lineno, source, target, in_function))

    visit(ast.parse(path.read_text(encoding="utf-8"), filename=str(rel)), False)
    return found


def scan(repo_root: pathlib.Path) -> Tuple[Dict[str, pathlib.Path], List[Import]]:
    """The tree's modules and every import statement in them."""
    modules = module_files(repo_root)
    found = [imp for path in modules.values() for imp in imports_of(path, repo_root, modules)]
    return modules, found


def room_of(module: str, modules: Dict[str, pathlib.Path]) -> Optional[str]:
    """The room a dotted module name belongs to: `ops/`, `registry.py`, `__init__.py`, `tools/`; None outside
    the tree.

    Args:
        module: a dotted module name, e.g. `rgd3d_plugin.ops.dispatch`.
        modules: the tree's modules (from `module_files`), which tell a module room from a package room.
    """
    parts = module.split(".")
    if parts[0] in SCRIPT_ROOMS:
        return parts[0] + "/"
    if parts[0] != PACKAGE:
        return None
    if len(parts) == 1:
        return ROOT_ROOM
    top = modules.get(f"{PACKAGE}.{parts[1]}")
    return parts[1] + ".py" if top is not None and top.name != "__init__.py" else parts[1] + "/"


def rooms_of_tree(repo_root: pathlib.Path) -> Set[str]:
    """The rooms that exist: each package and module directly under rgd3d_plugin/, its __init__.py, tools/, dev/."""
    rooms = {ROOT_ROOM} | {room + "/" for room in SCRIPT_ROOMS}
    for entry in (repo_root / PACKAGE).iterdir():
        if entry.is_dir() and (entry / "__init__.py").is_file():
            rooms.add(entry.name + "/")
        elif entry.suffix == ".py" and entry.name != "__init__.py":
            rooms.add(entry.name)
    return rooms


# ---------------------------------------------------------------------------------------------------------
# Reading the doc


def _table_after(marker: str, text: str) -> List[List[str]]:
    """The body rows of the Markdown table that follows `<!-- marker -->`, cells stripped of backticks."""
    lines = text.splitlines()
    tag = f"<!-- {marker} -->"
    if tag not in lines:
        raise ValueError(f"docs/architecture.md has no line {tag!r}")
    rows = []
    for line in lines[lines.index(tag) + 1:]:
        if not line.startswith("|"):
            if rows:
                break
            continue
        cells = [cell.strip().replace("`", "") for cell in line.strip().strip("|").split("|")]
        if not set("".join(cells)) <= set("-: "):
            rows.append(cells)
    if len(rows) < 2:
        raise ValueError(f"the table after {tag!r} has no rows")
    return rows[1:]  # the first row is the header


def _names(cell: str) -> frozenset:
    """The comma-separated names of a cell, each without its `(comment)`; none for an empty cell or `—`."""
    cell = re.sub(r"\s*\([^)]*\)", "", cell).strip()
    return frozenset() if cell in ("", NOTHING) else frozenset(name.strip() for name in cell.split(","))


def read_room_rules(text: str) -> Dict[str, RoomRule]:
    """The import-rules table: `| layer | room | may import | never loads |`, rooms written `ops/`, `registry.py`."""
    rules = {}
    for row in _table_after("import-rules", text):
        if len(row) != 4 or not row[0].isdigit():
            raise ValueError(f"import-rules row {row} must have 4 cells: layer (a number), room, may import, "
                             "never loads")
        layer, room, may, never = row
        if room in rules:
            raise ValueError(f"import-rules names the room {room} twice")
        rules[room] = RoomRule(int(layer), room, _names(may), _names(never))
    unknown = {r for rule in rules.values() for r in rule.may_import} - set(rules)
    if unknown:
        raise ValueError(f"import-rules allows imports of rooms it has no row for: {sorted(unknown)}")
    return rules


def read_light_modules(text: str) -> Dict[str, frozenset]:
    """The import-light table: `| module | importing it never loads |`."""
    return {row[0]: _names(row[1]) for row in _table_after("import-light", text)}


def read_narrow_imports(text: str) -> List[NarrowImport]:
    """The narrow-imports table: `| importing | imported | only through |`."""
    rows = []
    for row in _table_after("narrow-imports", text):
        if len(row) != 3 or not row[2]:
            raise ValueError(f"narrow-imports row {row} must have 3 cells: importing, imported, only through")
        rows.append(NarrowImport(row[0], row[1], tuple(sorted(_names(row[2])))))
    return rows


def read_shared_modules(text: str) -> List[SharedModule]:
    """The shared-modules table: `| module | imported by |`."""
    rows = []
    for row in _table_after("shared-modules", text):
        if len(row) != 2 or not _names(row[1]):
            raise ValueError(f"shared-modules row {row} must have 2 cells: module, imported by")
        rows.append(SharedModule(row[0], tuple(sorted(_names(row[1])))))
    return rows


def _text_block_after(marker: str, text: str) -> List[str]:
    """The lines of the ```text block that follows `<!-- marker -->`."""
    lines = text.splitlines()
    tag = f"<!-- {marker} -->"
    if tag not in lines:
        raise ValueError(f"docs/architecture.md has no line {tag!r}")
    start = lines.index(tag) + 1
    while not lines[start].startswith("```"):
        start += 1
    end = start + 1
    while end < len(lines) and not lines[end].startswith("```"):
        end += 1
    return lines[start + 1:end]


def read_layout(text: str) -> Set[str]:
    """The paths the layout block names, relative to the repository root (`rgd3d_plugin/ops/dispatch.py`).

    An entry line is indented two spaces per level and starts with its names (`a.py, b.py` or `dir/`), then
    two spaces and what they hold; any other line continues the description above it.
    """
    names, stack = set(), []
    for line in _text_block_after("layout", text):
        entry = re.match(rf"^( *)({LAYOUT_NAME}(?:, {LAYOUT_NAME})*)(?:  |$)", line)
        if not entry:
            continue
        depth = len(entry.group(1)) // 2
        if depth > len(stack):  # deeper than any open folder: a description's continuation
            continue
        stack = stack[:depth]
        for name in entry.group(2).split(", "):
            names.add("".join(stack) + name)
        last = entry.group(2).split(", ")[-1]
        if last.endswith("/"):
            stack.append(last)
    return names


def read_test_folders(text: str) -> Set[str]:
    """The folders of tests/ beside the package's mirror: each line `tests/<name>/` of the ```text block after
    `<!-- test-folders -->` (a line `tests/<room>/...` describes the mirror itself)."""
    folders = set()
    for line in _text_block_after("test-folders", text):
        entry = re.match(r"^tests/([\w-]+)/(?:  |$)", line)
        if entry:
            folders.add(entry.group(1))
    return folders


# ---------------------------------------------------------------------------------------------------------
# The checks: each returns its violations as sentences, empty when the tree keeps the rule


def mirror_violations(repo_root: pathlib.Path, extras: Set[str]) -> List[str]:
    """Folders of tests/ that mirror no package of rgd3d_plugin/ (same relative path) and are not one of
    `extras`, and extras that do not exist."""
    tests = repo_root / "tests"
    problems = []
    for folder in sorted(path for path in tests.rglob("*") if path.is_dir()):
        relative = folder.relative_to(tests)
        if any(part.startswith(".") or part == "__pycache__" for part in relative.parts) or relative.parts[0] in extras:
            continue
        if not (repo_root / PACKAGE / relative / "__init__.py").is_file():
            problems.append(f"tests/{relative.as_posix()}/ mirrors no package of {PACKAGE}/ and is not named "
                            "after <!-- test-folders --> in docs/architecture.md")
    for name in sorted(extras):
        if not (tests / name).is_dir():
            problems.append(f"docs/architecture.md names tests/{name}/, which does not exist")
    return problems


def missing_mirror_violations(repo_root: pathlib.Path) -> List[str]:
    """Packages of rgd3d_plugin/ (each folder with an `__init__.py`) whose mirror folder of tests/ holds no
    `test_*.py` file, at any depth."""
    package = repo_root / PACKAGE
    problems = []
    for init in python_files(package):
        if init.name != "__init__.py" or init.parent == package:
            continue
        relative = init.parent.relative_to(package).as_posix()
        if not any((repo_root / "tests" / relative).rglob("test_*.py")):
            problems.append(f"{PACKAGE}/{relative}/ has no tests: tests/{relative}/ holds no test_*.py file")
    return problems


def room_violations(found: Iterable[Import], modules: Dict[str, pathlib.Path],
                    rules: Dict[str, RoomRule]) -> List[str]:
    """Imports of a room the importing room may not import, a private module of another room, or a room
    the table does not know."""
    problems = []
    for imp in found:
        source, target = room_of(imp.source, modules), room_of(imp.target, modules)
        if target is None or target == source:
            continue
        if source not in rules or target not in rules:
            missing = source if source not in rules else target
            problems.append(f"{imp.where()}: the room {missing} has no row in the import-rules table")
        elif target not in rules[source].may_import:
            problems.append(f"{imp.where()}: {source} may not import {target}")
        elif any(part.startswith("_") and not part.startswith("__") for part in imp.target.split(".")):
            problems.append(f"{imp.where()}: a private module of another room")
    return problems


def room_graph(found: Iterable[Import], modules: Dict[str, pathlib.Path]) -> Dict[str, Dict[str, Import]]:
    """Room -> imported room -> the first import statement that makes the edge."""
    graph = {}
    for imp in found:
        source, target = room_of(imp.source, modules), room_of(imp.target, modules)
        if source and target and source != target:
            graph.setdefault(source, {}).setdefault(target, imp)
    return graph


def find_cycle(edges: Dict[str, Iterable[str]]) -> Optional[List[str]]:
    """One cycle of a directed graph as [a, b, ..., a], or None."""
    state = {}

    def walk(node, path):
        state[node] = "open"
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == "open":
                return path[path.index(nxt):] + [nxt]
            if nxt not in state:
                cycle = walk(nxt, path + [nxt])
                if cycle:
                    return cycle
        state[node] = "done"
        return None

    for start in sorted(edges):
        if start not in state:
            cycle = walk(start, [start])
            if cycle:
                return cycle
    return None


def cycle_violations(found: Sequence[Import], modules: Dict[str, pathlib.Path]) -> List[str]:
    """One cycle of the rooms' import graph, each edge with the statement that makes it, or nothing."""
    graph = room_graph(found, modules)
    cycle = find_cycle({room: targets.keys() for room, targets in graph.items()})
    if cycle is None:
        return []
    steps = [f"{a} -> {b} at {graph[a][b].where()}" for a, b in zip(cycle, cycle[1:])]
    return ["an import cycle between rooms: " + "; ".join(steps)]


def _loaded(starts: Iterable[Import], by_source: Dict[str, List[Import]], modules: Dict[str, pathlib.Path],
            libraries: frozenset, seen: Set[str]) -> List[str]:
    """Follows imports from `starts` through the tree's module-level imports (parent packages included; the
    modules in `seen` are taken as already followed) and reports each import of one of `libraries`, with the
    chain of statements that reaches it (the first chain found for each module)."""
    problems, seen = [], set(seen)
    queue = [(imp, []) for imp in starts]
    while queue:
        imp, chain = queue.pop(0)
        chain = chain + [imp]
        if imp.target.split(".")[0] in libraries:
            problems.append(" -> ".join(step.where() for step in chain))
            continue
        parts = imp.target.split(".")
        for n in range(1, len(parts) + 1):
            module = ".".join(parts[:n])
            if module in modules and module not in seen:
                seen.add(module)
                queue += [(nxt, chain) for nxt in by_source.get(module, []) if not nxt.function_level]
    return problems


def library_violations(found: Sequence[Import], modules: Dict[str, pathlib.Path],
                       rules: Dict[str, RoomRule]) -> List[str]:
    """A room's `never loads` libraries: none is imported by the room's own code (at any level) nor by what
    that code imports, at module level, in turn."""
    by_source = {}
    for imp in found:
        by_source.setdefault(imp.source, []).append(imp)
    problems = []
    for rule in rules.values():
        if rule.never_loads:
            own = [imp for imp in found if room_of(imp.source, modules) == rule.room]
            problems += [f"{rule.room} must not load {'/'.join(sorted(rule.never_loads))}: {chain}"
                         for chain in _loaded(own, by_source, modules, rule.never_loads, set())]
    return problems


def light_import_violations(found: Sequence[Import], modules: Dict[str, pathlib.Path],
                            light: Dict[str, frozenset]) -> List[str]:
    """Importing each module of the import-light table loads none of its libraries (module-level closure)."""
    by_source = {}
    for imp in found:
        by_source.setdefault(imp.source, []).append(imp)
    problems = []
    for module, libraries in light.items():
        if module not in modules:
            problems.append(f"the import-light table names {module}, which is not a module of the tree")
            continue
        parts = module.split(".")
        executed = {".".join(parts[:n]) for n in range(1, len(parts) + 1)} & set(modules)
        starts = [imp for name in sorted(executed, key=len) for imp in by_source.get(name, [])
                  if not imp.function_level]
        problems += [f"import {module} must not load {'/'.join(sorted(libraries))}: {chain}"
                     for chain in _loaded(starts, by_source, modules, libraries, executed)]
    return problems


def _dotted(path: str) -> str:
    """`datasets/kitti_io.py` -> `rgd3d_plugin.datasets.kitti_io`; `models/layers/` -> `rgd3d_plugin.models.layers`;
    `__init__.py` -> `rgd3d_plugin`."""
    path = path[:-len(".py")] if path.endswith(".py") else path.rstrip("/")
    return ".".join([PACKAGE] + [part for part in path.split("/") if part != "__init__"])


def _within(module: str, other: str) -> bool:
    """Whether the dotted `module` is `other` or one of its submodules."""
    return module == other or module.startswith(other + ".")


def _part(module: str, place: str, modules: Dict[str, pathlib.Path]) -> Optional[str]:
    """Which part of `place` (a module `a/b.py`, a room `evaluation/`, or each subpackage of a room, `models/*/`, as
    the doc's tables write them) the dotted `module` belongs to: the place itself, or the subpackage's name for
    `models/*/`; None outside it (for `models/*/`, also the modules directly in models/)."""
    base = _dotted(place[:-len("*/")] if place.endswith("*/") else place)
    if place.endswith(".py"):
        return base if module == base else None
    if not _within(module, base):
        return None
    if not place.endswith("*/"):
        return base
    child = module[len(base) + 1:].split(".")[0]
    path = modules.get(f"{base}.{child}") if child else None
    return child if path is not None and path.name == "__init__.py" else None


def narrow_import_violations(found: Iterable[Import], modules: Dict[str, pathlib.Path],
                             rows: Sequence[NarrowImport]) -> List[str]:
    """Imports from one room (or part) into another that target none of the modules its row allows, and allowed
    modules that are no module of the tree."""
    problems = [f"the narrow-imports table names {path}, which is not a module of the tree"
                for row in rows for path in row.only if _dotted(path) not in modules]
    for imp in found:
        for row in rows:
            source, target = _part(imp.source, row.importing, modules), _part(imp.target, row.imported, modules)
            if source is None or target is None or source == target:
                continue
            if not any(_within(imp.target, _dotted(path)) for path in row.only):
                problems.append(f"{imp.where()}: {row.importing} imports {row.imported} only through "
                                f"{', '.join(row.only)}")
    return problems


def shared_module_violations(found: Iterable[Import], modules: Dict[str, pathlib.Path],
                             rows: Sequence[SharedModule]) -> List[str]:
    """Shared modules that one of their named importers does not import (at any level), and names that are no
    module or room of the tree."""
    found = list(found)
    problems = []
    for row in rows:
        shared = _dotted(row.module)
        for place in (row.module,) + row.importers:
            if _dotted(place) not in modules:
                problems.append(f"the shared-modules table names {place}, which is not a module of the tree")
        for importer in row.importers:
            if not any(_part(imp.source, importer, modules) and _within(imp.target, shared) for imp in found):
                problems.append(f"the shared-modules table says {importer} imports {row.module}; it does not")
    return problems


def layout_violations(repo_root: pathlib.Path, named: Set[str]) -> List[str]:
    """Every package and module of rgd3d_plugin/ is named in the layout, and every name there exists."""
    wanted = set()
    for path in python_files(repo_root / PACKAGE):
        rel = path.relative_to(repo_root)
        wanted.add(rel.parent.as_posix() + "/" if path.name == "__init__.py" else rel.as_posix())
    missing = sorted(wanted - named)
    stale = sorted(n for n in named if not (repo_root / n).exists())
    return ([f"the layout of docs/architecture.md leaves out {name}" for name in missing]
            + [f"the layout of docs/architecture.md names {name}, which does not exist" for name in stale])


def upward_allowances(rules: Dict[str, RoomRule]) -> List[Tuple[str, str]]:
    """(room, other) for each room allowed to import a room of its own layer or above."""
    return [(rule.room, other) for rule in rules.values() for other in sorted(rule.may_import)
            if rules[other].layer >= rule.layer]
