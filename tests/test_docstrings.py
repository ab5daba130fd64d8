"""Public functions of the listed modules carry numpydoc ``Parameters`` and ``Returns`` sections.

The check reads the source (AST, nothing is imported). Public means a top-level function, or a
method of a top-level class, whose name (and its class's) does not start with ``_``. A function
with parameters (``self`` and ``cls`` aside; ``*args`` and ``**kwargs`` by their names) needs a
``Parameters`` section naming each of them; one with a non-None return annotation, a
``return <value>`` or a ``yield`` needs a ``Returns`` or ``Yields`` section.
"""

import ast
import inspect
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# One module a line, sorted: modules converted to numpydoc join the list.
NUMPYDOC_MODULES = (
    "design/metrics.py",
    "design/noise.py",
    "design/plants/__init__.py",
    "design/plants/bounce_pitch.py",
    "design/plants/bounce_pitch_kernel.py",
    "design/plants/calibration.py",
    "design/plants/identified.py",
    "design/plants/plant_dispatch.py",
    "design/plants/rig_twin.py",
    "design/plants/rig_twin_kernel.py",
    "design/plants/rig_twin_params.py",
    "design/plants/rig_twin_realism.py",
    "design/plants/rig_twin_setup.py",
    "design/plants/shaker_table.py",
    "design/plants/thesis_sim.py",
    "design/plants/twin_validation.py",
    "design/power.py",
    "design/road.py",
    "fitting/__init__.py",
    "fitting/compare.py",
    "fitting/compiled.py",
    "fitting/data.py",
    "fitting/fit.py",
    "fitting/fit_problem.py",
    "fitting/fit_statistics.py",
    "fitting/fit_plots.py",
    "fitting/gof.py",
    "fitting/model_response.py",
    "fitting/models.py",
    "seatbase/__init__.py",
    "seatbase/errors.py",
    "seatbase/files.py",
    "seatbase/kernel_cache.py",
    "seatbase/shipped.py",
    "seatbase/units.py",
    "sysid/check.py",
    "sysid/convert.py",
    "sysid/fir.py",
    "sysid/iso2631.py",
    "sysid/lab_files.py",
    "sysid/mimo.py",
    "sysid/path_plots.py",
    "sysid/reproduce.py",
    "sysid/standin.py",
    "sysid/timeseries.py",
)

PARAMETER_SECTIONS = ("Parameters", "Other Parameters")
RETURN_SECTIONS = ("Returns", "Yields")


def _sections(docstring: str) -> dict[str, list[str]]:
    """Section title -> its lines (a title is a line underlined with dashes)."""
    lines = inspect.cleandoc(docstring).splitlines()
    sections: dict[str, list[str]] = {}
    current = None
    i = 0
    while i < len(lines):
        line = lines[i]
        underline = lines[i + 1].strip() if i + 1 < len(lines) else ""
        if line.strip() and not line[0].isspace() and underline and set(underline) == {"-"}:
            current = line.strip()
            sections[current] = []
            i += 2
            continue
        if current is not None:
            sections[current].append(line)
        i += 1
    return sections


def _documented_names(lines: list[str]) -> set[str]:
    """Names of the entries ``name : type`` (or ``a, b : type``, ``*args``) of a section."""
    names = set()
    for line in lines:
        if not line.strip() or line[0].isspace():
            continue
        head = line.split(" : ", 1)[0] if " : " in line else line
        names.update(part.strip().lstrip("*") for part in head.split(","))
    return names


def _parameters(node: ast.FunctionDef | ast.AsyncFunctionDef) -> list[str]:
    args = node.args
    names = [a.arg for a in (*args.posonlyargs, *args.args, *args.kwonlyargs)]
    names += [a.arg for a in (args.vararg, args.kwarg) if a is not None]
    return [name for name in names if name not in ("self", "cls")]


def _own_nodes(node: ast.AST):
    """The nodes of a function's body, not those of the functions or classes inside it."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda | ast.ClassDef):
            continue
        yield child
        yield from _own_nodes(child)


def _is_none(node: ast.expr | None) -> bool:
    return isinstance(node, ast.Constant) and node.value is None


def _returns_value(node: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    if node.returns is not None and not _is_none(node.returns):
        return True
    for child in _own_nodes(node):
        if isinstance(child, ast.Return) and child.value is not None \
                and not _is_none(child.value):
            return True
        if isinstance(child, ast.Yield | ast.YieldFrom):
            return True
    return False


def _public_functions(tree: ast.Module):
    """(qualified name, node) of the module's public functions and public methods."""
    for node in tree.body:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) \
                and not node.name.startswith("_"):
            yield node.name, node
        elif isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
            for item in node.body:
                if isinstance(item, ast.FunctionDef | ast.AsyncFunctionDef) \
                        and not item.name.startswith("_"):
                    yield f"{node.name}.{item.name}", item


def numpydoc_offences(source: str, where: str) -> list[str]:
    """One line per public function of ``source`` whose docstring lacks a required section."""
    offences = []
    for name, node in _public_functions(ast.parse(source)):
        at = f"{where}:{node.lineno} {name}"
        docstring = ast.get_docstring(node, clean=False)
        if not docstring:
            offences.append(f"{at}: no docstring")
            continue
        sections = _sections(docstring)
        parameters = _parameters(node)
        if parameters:
            found = [s for s in PARAMETER_SECTIONS if s in sections]
            if not found:
                offences.append(f"{at}: no Parameters section")
            else:
                named = set().union(*(_documented_names(sections[s]) for s in found))
                missing = [p for p in parameters if p not in named]
                if missing:
                    offences.append(f"{at}: Parameters does not name {', '.join(missing)}")
        if _returns_value(node) and not any(sections.get(s) for s in RETURN_SECTIONS):
            offences.append(f"{at}: no Returns section")
    return offences


def test_the_listed_modules_exist():
    assert [m for m in NUMPYDOC_MODULES if not (ROOT / m).is_file()] == []


def test_public_functions_have_numpydoc_parameters_and_returns():
    offences = []
    for module in NUMPYDOC_MODULES:
        offences += numpydoc_offences((ROOT / module).read_text(), module)
    assert not offences, f"{len(offences)} docstrings to complete:\n" + "\n".join(offences)


_GOOD = '''
def scale(x_m, factor=2.0, *rest, **options):
    """Scale a length.

    Parameters
    ----------
    x_m : float
        Length in m.
    factor : float, optional
        Multiplier.
    *rest : float
        Ignored.
    **options : dict
        Ignored.

    Returns
    -------
    float
        The scaled length in m.
    """
    return x_m * factor
'''


def test_the_check_accepts_a_complete_docstring():
    assert numpydoc_offences(_GOOD, "good.py") == []


def test_the_check_names_each_missing_section_and_parameter():
    no_returns = _GOOD.replace("Returns\n    -------", "Notes\n    -----")
    no_factor = _GOOD.replace("factor : float, optional", "scale : float, optional")
    no_parameters = _GOOD.replace("Parameters\n    ----------", "Notes\n    -----")
    method = "class Box:\n    def size(self):\n        '''Size.'''\n        return 1\n"
    private = "def _hidden(x):\n    return x\nclass _Box:\n    def size(self, a):\n        pass\n"
    assert numpydoc_offences(no_returns, "m.py") == ["m.py:2 scale: no Returns section"]
    assert numpydoc_offences(no_factor, "m.py") == ["m.py:2 scale: Parameters does not name factor"]
    assert numpydoc_offences(no_parameters, "m.py") == ["m.py:2 scale: no Parameters section"]
    assert numpydoc_offences(method, "m.py") == ["m.py:2 Box.size: no Returns section"]
    assert numpydoc_offences(private, "m.py") == []
    assert numpydoc_offences("def f(a):\n    pass\n", "m.py") == ["m.py:1 f: no docstring"]
