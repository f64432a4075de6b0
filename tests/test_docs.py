"""The docs cannot drift from the code: every function a page includes exists in its source,
and every code example on a page runs and prints what the page says it prints.

The pages (docs/**/*.md) pull code in two ways: `literalinclude` with `:pyobject:` for Python
and the `cudaobject` directive (docs/_ext/cudaobject.py) for CUDA functions. The examples are
`testcode` blocks, each followed by its `testoutput`; a page's blocks run in order in one
namespace, as Sphinx's doctest builder would run them. The HTML build itself (warnings as
errors, figures included) runs in .ci/run.
"""

from __future__ import annotations

import ast
import contextlib
import doctest
import io
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS / "_ext"))

from cudasource import find_cuda_function  # noqa: E402

PAGES = sorted(p for p in DOCS.rglob("*.md")  # conf.py leaves out _build/ and figures/
               if not {"_build", "figures"} & set(p.relative_to(DOCS).parts))

# ```{name} ARGS  followed by  :option: value  lines, then the content up to the fence
_DIRECTIVE = re.compile(
    r"^(?P<fence>`{3,})\{(?P<name>[\w-]+)\}[ \t]*(?P<args>[^\n]*)\n"
    r"(?P<options>(?::[\w-]+:[^\n]*\n)*)(?P<body>.*?)^(?P=fence)[ \t]*$",
    re.M | re.S,
)


def directives(page: Path, name: str) -> list[dict]:
    """Every `name` directive of a page: its arguments, options and body, in page order."""
    found = []
    for match in _DIRECTIVE.finditer(page.read_text()):
        if match["name"] != name:
            continue
        options = dict(re.findall(r"^:([\w-]+):[ \t]*([^\n]*)$", match["options"], re.M))
        found.append({"args": match["args"].split(), "options": options,
                      "body": match["body"], "page": page})
    return found


def python_object_exists(source: str, dotted: str) -> bool:
    """Is `dotted` (a function or class, or Class.method) defined at top level of `source`?"""
    scope = ast.parse(source).body
    for part in dotted.split("."):
        nodes = [n for n in scope if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef
                                                 | ast.ClassDef) and n.name == part]
        if not nodes:
            return False
        scope = nodes[0].body if isinstance(nodes[0], ast.ClassDef) else []
    return True


LITERAL_INCLUDES = [d for page in PAGES for d in directives(page, "literalinclude")]
CUDA_OBJECTS = [d for page in PAGES for d in directives(page, "cudaobject")]


def _label(d: dict) -> str:
    what = d["options"].get("pyobject") or (d["args"][1] if len(d["args"]) > 1 else "")
    return f"{d['page'].relative_to(DOCS)}:{d['args'][0]}:{what}"


def test_the_pages_include_code_from_the_sources():
    assert len(LITERAL_INCLUDES) >= 30 and len(CUDA_OBJECTS) >= 20


@pytest.mark.parametrize("include", LITERAL_INCLUDES, ids=_label)
def test_every_literalinclude_names_code_that_exists(include):
    path = (include["page"].parent / include["args"][0]).resolve()
    assert path.is_file(), f"{include['args'][0]} (from {include['page'].name}) does not exist"
    text = path.read_text()
    if "pyobject" in include["options"]:
        name = include["options"]["pyobject"]
        assert python_object_exists(text, name), f"{path.name} defines no {name!r}"
    for option in ("start-at", "end-at", "start-after", "end-before"):
        if option in include["options"]:
            marker = include["options"][option].strip().strip('"')
            assert marker in text, f"{path.name} has no {marker!r} ({option})"


@pytest.mark.parametrize("cuda", CUDA_OBJECTS, ids=_label)
def test_every_cudaobject_names_a_kernel_that_exists(cuda):
    rel, name = cuda["args"]
    path = (cuda["page"].parent / rel).resolve()
    func = find_cuda_function(path.read_text(), name)
    assert func.text.rstrip().endswith("}") and name in func.text


_PLOT = re.compile(r"^\.\. plot:: (\S+)", re.M)


def _referenced_files() -> list[tuple[Path, str, Path]]:
    """(page, what, path) of every image, include, results record and plot script a page
    names: a missing one fails the -W build, and this says which."""
    out = []
    for page in PAGES:
        for name in ("image", "figure", "include", "results-markdown"):
            for d in directives(page, name):
                out.append((page, name, (page.parent / d["args"][0]).resolve()))
        for script in _PLOT.findall(page.read_text()):
            out.append((page, "plot", (DOCS / script).resolve()))
    return out


def test_every_file_a_page_shows_exists():
    files = _referenced_files()
    assert len([f for f in files if f[1] == "plot"]) >= 9
    missing = [f"{page.relative_to(DOCS)}: {what} {path}" for page, what, path in files
               if not path.is_file()]
    assert not missing, "\n".join(missing)


# ----------------------------------------------------------------- the checks themselves
def test_python_object_check_fails_for_a_name_that_is_gone():
    source = "def kept():\n    pass\n\nclass Backend:\n    def step(self):\n        pass\n"
    assert python_object_exists(source, "kept")
    assert python_object_exists(source, "Backend.step")
    assert not python_object_exists(source, "removed")
    assert not python_object_exists(source, "Backend.removed")


CUDA_SAMPLE = """\
// a comment with braces { and a fake __global__ void decoy( in it
#define N 3
// ------------------------------------------ kernels (a section rule, left out)
// W = alpha_d w(q)
__device__ __forceinline__ float kernel_w(float q) {
    const char* s = "}";  // a brace in a string
    if (q > 2.0f) { return 0.0f; }
    return q;
}

extern "C" __global__ void step(
    float* x,   // output: (n,) positions (a comment with a ')')
    int n)      // input: count
{
    int i = blockIdx.x;
    if (i < n) { x[i] = kernel_w(x[i]); }
}
"""


def test_cuda_function_is_cut_out_by_brace_matching():
    kernel_w = find_cuda_function(CUDA_SAMPLE, "kernel_w")
    assert kernel_w.first_line == 4  # the comment right above comes along, the rule not
    assert kernel_w.last_line == 9
    assert kernel_w.text.splitlines()[-1] == "}"
    step = find_cuda_function(CUDA_SAMPLE, "step", with_comment=False)
    assert step.text.startswith('extern "C" __global__ void step(')
    assert step.last_line == len(CUDA_SAMPLE.splitlines())


@pytest.mark.parametrize("name", ["decoy", "missing", "kernel"])
def test_cuda_function_that_is_not_defined_is_an_error(name):
    with pytest.raises(ValueError, match="no __global__ or __device__ function"):
        find_cuda_function(CUDA_SAMPLE, name)


def test_cuda_function_defined_twice_is_an_error():
    with pytest.raises(ValueError, match="defined 2 times"):
        find_cuda_function(CUDA_SAMPLE + CUDA_SAMPLE, "step")


# ----------------------------------------------------------------- the examples run
def _examples(page: Path) -> list[tuple[str, str | None, int]]:
    """(code, expected output or None, doctest option flags) of each testcode block."""
    text = page.read_text()
    blocks = [m for m in _DIRECTIVE.finditer(text) if m["name"] in ("testcode", "testoutput")]
    out = []
    for i, block in enumerate(blocks):
        if block["name"] != "testcode":
            continue
        following = blocks[i + 1] if i + 1 < len(blocks) else None
        expected, flags = None, 0
        if following is not None and following["name"] == "testoutput":
            expected = following["body"]
            if "NORMALIZE_WHITESPACE" in following["options"]:
                flags |= doctest.NORMALIZE_WHITESPACE
            if "ELLIPSIS" in following["options"]:
                flags |= doctest.ELLIPSIS
        out.append((block["body"], expected, flags))
    return out


PAGES_WITH_EXAMPLES = [p for p in PAGES if _examples(p)]


def test_pages_have_examples():
    assert len(PAGES_WITH_EXAMPLES) >= 8


@pytest.mark.parametrize("page", PAGES_WITH_EXAMPLES, ids=lambda p: str(p.relative_to(DOCS)))
def test_page_examples_run_and_print_what_the_page_shows(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__docs__"}
    checker = doctest.OutputChecker()
    for code, expected, flags in _examples(page):
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            exec(compile(code, f"{page.name}:testcode", "exec"), namespace)
        if expected is not None:
            got = printed.getvalue()
            want = expected if expected.endswith("\n") else expected + "\n"
            assert checker.check_output(want, got, flags), (
                f"{page.name}: the example printed\n{got}\nthe page shows\n{want}")
