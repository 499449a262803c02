"""Checks on the code itself: which modules name which method (identifiers and string
literals; comments and docstrings, which document, are left out), so that a method's knowledge
stays in its module and a cost knows no method."""

import ast
import re
from pathlib import Path

import pytest

from stereomatch import registry

SRC = Path(__file__).resolve().parents[1] / "src" / "stereomatch"


def _words(path: Path) -> set[str]:
    """Whole words of the identifiers and string literals of ``path`` (not docstrings)."""
    tree = ast.parse(path.read_text())
    docstrings = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                docstrings.add(id(first.value))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            out.add(node.id)
        elif isinstance(node, ast.Attribute):
            out.add(node.attr)
        elif isinstance(node, (ast.FunctionDef, ast.ClassDef, ast.arg)):
            out.add(getattr(node, "name", None) or node.arg)
        elif isinstance(node, ast.keyword) and node.arg:
            out.add(node.arg)
        elif isinstance(node, ast.alias):
            out.update(re.findall(r"\w+", node.name))
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings:
            out.update(re.findall(r"\w+", node.value))
    return out


WORDS = {p.relative_to(SRC).as_posix(): _words(p) for p in SRC.rglob("*.py")}


def _naming(name: str) -> set[str]:
    return {f for f, words in WORDS.items() if name in words}


def _module_of(method: str) -> str:
    return registry.method_spec(method).match.__module__.removeprefix("stereomatch.").replace(".", "/") + ".py"


@pytest.mark.parametrize("method", [m for m in registry.METHODS if m not in registry.PAPER_METHODS])
def test_a_method_beyond_the_paper_is_named_only_in_its_module(method):
    assert _naming(method) <= {_module_of(method)}


@pytest.mark.parametrize("method", registry.PAPER_METHODS)
def test_a_paper_method_is_named_only_in_its_module_the_presets_and_the_claims(method):
    assert _naming(method) <= {_module_of(method), "presets.py", "tables.py", "claims.py"}


def test_no_cost_module_names_a_method():
    costs = {f for f in WORDS if f.startswith("costs/")}
    for method in registry.METHODS:
        assert not (_naming(method) & costs), method


# ---------------------------------------------------------------------------------------------
# Layering: every import (function-level ones included) goes to the same layer or a lower one,
# the steps of one layer stay independent, and no module imports itself through others.
# ---------------------------------------------------------------------------------------------
LAYERS = [
    # 0: no stereomatch module above; scoring depends on no step
    {"spec", "option_spec", "io", "memory", "_kernels", "features", "texture", "difficulty", "families", "metrics",
     "presets", "directions", "support", "discovery", "depth", "disparity", "confidence", "bands", "match_checks",
     "disparity_range", "bound", "selections", "scratch", "prefetch"},
    {"costs", "aggregation", "datasets", "preprocess"},  # 1: ingredients
    {"methods", "refinement"},  # 2: the steps
    {"registry", "options"},  # 3
    {"timing", "tuning", "protocol", "evidence", "pipeline_config", "plan", "tables", "figures", "listing",
     "report", "claims"},  # 4
    {"cli", "commands", "arguments", "__main__", ""},  # 5: the interfaces ("" is the package itself)
]  # fmt: skip
#: Packages of one layer that must not import each other.
SIBLINGS = [("methods", "refinement"), ("costs", "aggregation"), ("costs", "datasets"), ("aggregation", "datasets")]


def _module_name(path: Path) -> str:
    parts = path.relative_to(SRC).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in SRC.rglob("*.py")}


def _runtime_nodes(tree):
    """Every node of ``tree`` but those under ``if TYPE_CHECKING:`` (imports for annotations
    only, which never run and so make no cycle)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and isinstance(child.test, ast.Name) and child.test.id == "TYPE_CHECKING":
                stack.extend(child.orelse)
                continue
            stack.append(child)


def _imports(name: str) -> set[str]:
    """The stereomatch modules ``name`` imports anywhere in its file (relative names resolved;
    ``from stereomatch import io`` is an import of ``io``)."""
    path = MODULES[name]
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in _runtime_nodes(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".") if package else []
                base = base[: len(base) - (node.level - 1)] if node.level > 1 else base
                target = ".".join([*base, *([node.module] if node.module else [])])
            elif (node.module or "").startswith("stereomatch"):
                target = node.module.removeprefix("stereomatch").lstrip(".")
            else:
                continue
            subs = [f"{target}.{a.name}".lstrip(".") for a in node.names]
            found = [s for s in subs if s in MODULES]
            out.update(found or [target])
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("stereomatch"):
                    out.add(a.name.removeprefix("stereomatch").lstrip("."))
    return {m for m in out if m != name}


def _layer(name: str) -> int:
    top = name.split(".")[0]
    for i, layer in enumerate(LAYERS):
        if top in layer:
            return i
    raise AssertionError(f"module {name!r} has no layer in LAYERS: give it one")


def test_every_module_has_a_layer():
    for name in MODULES:
        _layer(name)


def test_imports_go_down_the_layers_only():
    bad = [f"{m} (layer {_layer(m)}) imports {t} (layer {_layer(t)})" for m in MODULES for t in _imports(m)
           if _layer(t) > _layer(m)]  # fmt: skip
    assert not bad, bad


@pytest.mark.parametrize("a, b", SIBLINGS)
def test_sibling_packages_of_a_layer_are_independent(a, b):
    for m in MODULES:
        top = m.split(".")[0]
        if top in (a, b):
            other = b if top == a else a
            assert not [t for t in _imports(m) if t.split(".")[0] == other], m


def test_no_import_cycles():
    graph = {m: {t for t in _imports(m) if t in MODULES} for m in MODULES}
    # a package's __init__ importing its own submodules is how a package is made, not a cycle
    graph = {m: {t for t in ts if not t.startswith(m + ".")} if m else set() for m, ts in graph.items()}
    state: dict[str, int] = {}

    def visit(m, stack):
        state[m] = 1
        for t in graph[m]:
            if state.get(t) == 1:
                raise AssertionError(" -> ".join([*stack[stack.index(t) :], t]))
            if t not in state:
                visit(t, [*stack, t])
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m, [m])


def test_scoring_and_the_steps_share_nothing_but_the_base():
    assert _imports("metrics") <= set()
    for m in MODULES:
        if m.startswith("refinement"):
            assert not [t for t in _imports(m) if t.startswith("methods")], m


# ---------------------------------------------------------------------------------------------
# Options namespaced by their owner: no clashes, old spellings for one release, hooks private.
# ---------------------------------------------------------------------------------------------
def test_every_cost_and_step_option_is_namespaced_and_unique():
    from stereomatch import discovery

    owners = discovery.owners()  # raises on a clash
    for m in registry.METHODS:
        opts = registry.method_options(m)
        for name, (owner, key, _) in registry.owned_options().items():
            assert name == f"{owner}.{key}" and name in opts
        own = registry.method_spec(m).options
        assert not [k for k in own if "." in k], m  # a method's own options are bare
        assert set(own).isdisjoint(registry.owned_options())
    assert {"census", "cbca", "fill", "lr_check"} <= set(owners)


@pytest.mark.parametrize(
    "given, canonical",
    [({"cbca_arm": 9}, {"cbca.arm": 9}), ({"cbca.arm": 9}, {"cbca.arm": 9}), ({"cbca": {"arm": 9}}, {"cbca.arm": 9}),
     ({"speckle_range": 3.0}, {"speckle.range": 3.0}), ({"zero_mean": True}, {"ncc.zero_mean": True})],
)  # fmt: skip
def test_every_spelling_reaches_one_option(given, canonical):
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert registry.normalize_options("sgm", given) == canonical
    old = [k for k in given if "_" in k or k == "zero_mean"]
    msgs = [str(w.message) for w in caught if issubclass(w.category, FutureWarning)]
    assert len(msgs) == len(old) and all("\n" not in m and "is deprecated, write" in m for m in msgs)


def test_one_option_given_twice_is_refused():
    with pytest.raises(ValueError, match=r"options.sgm.cbca.arm: given twice"):
        registry.normalize_options("sgm", {"cbca_arm": 9, "cbca.arm": 11})


def test_a_test_hook_is_not_a_user_option():
    assert "reference" in registry.method_options("bm") and "reference" not in registry.user_options("bm")
    with pytest.raises(KeyError, match=r"\['reference'\] is a test hook, not an option"):
        registry.check_options("bm", {"reference": True}, hooks=False)
    from stereomatch.listing import describe

    assert "    reference = " not in describe()


def test_a_namespace_clash_between_packages_is_an_error_naming_both(tmp_path, monkeypatch):
    """A plugin cost called ``fill`` would own ``fill.*`` like the refinement step: refused at
    discovery, naming both packages."""
    from helpers import plugin_site

    from stereomatch import discovery

    source = ("from stereomatch.costs import sad\nimport dataclasses\n"
              "SPEC = dataclasses.replace(sad.SPEC, name='fill')\n")  # fmt: skip
    site = plugin_site(tmp_path / "site", "stereomatch-clash", "[stereomatch.costs]\nfill = stereomatch_clash:SPEC\n",
                       {"stereomatch_clash": source})  # fmt: skip
    monkeypatch.syspath_prepend(str(site))
    registry._reload()
    try:
        with pytest.raises(ValueError, match=r"namespace 'fill' is taken twice: stereomatch.costs 'fill' of package "
                                             r"'stereomatch-clash' and stereomatch.refinements 'fill' of package "
                                             r"'stereomatch'"):  # fmt: skip
            discovery.owners()
    finally:
        registry._reload()


def test_the_protocol_combinations_are_one_list_from_the_specs():
    import importlib.util

    labels = registry.protocol_combinations()
    assert labels[0] == "sgm-census" and "sgm+cbca-census" in labels
    root = SRC.parents[1]
    for path in (root / "tools" / "update_docs.py", root / "benchmarks" / "bench_protocol.py"):
        text = path.read_text()
        assert "protocol_combinations()" in text and '"sgm-census"' not in text and '("sgm", "census")' not in text
    spec = importlib.util.spec_from_file_location("update_docs", root / "tools" / "update_docs.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert list(mod.BEYOND) == labels
