"""Sphinx directive `cudaobject`: one CUDA function shown from its source file, by name.

    ```{cudaobject} ../../gpu/density.cu compute_density_rate
    ```

finds the `__global__` or `__device__` function `compute_density_rate` in the file (the
declaration up to the brace that closes its body, found by brace matching that skips
comments, strings and character literals), with the `//` comment block right above it (up
to a `// -----` section rule), and shows it as a CUDA code block with the file's own line
numbers. A name that is not defined
in the file, or defined more than once, is an error: a page cannot show a kernel that no
longer exists. The literalinclude `:pyobject:` option does the same for Python.

`cudasource.find_cuda_function` is the plain function behind it (tests/test_docs.py calls
it too).
"""

from __future__ import annotations

from pathlib import Path

from cudasource import find_cuda_function
from docutils import nodes
from docutils.parsers.rst import directives
from sphinx.util.docutils import SphinxDirective


class CudaObject(SphinxDirective):
    """```{cudaobject} PATH FUNCTION``` (PATH relative to the page, or /-rooted at docs/)."""

    required_arguments = 2
    option_spec = {
        "caption": directives.unchanged,
        "no-comment": directives.flag,
    }

    def run(self) -> list[nodes.Node]:
        rel, name = self.arguments
        rel_path, path = self.env.relfn2path(rel)
        self.env.note_dependency(rel_path)
        try:
            text = Path(path).read_text()
        except OSError as err:
            raise self.error(f"cudaobject: cannot read {rel!r}: {err}") from err
        try:
            func = find_cuda_function(text, name, with_comment="no-comment" not in self.options)
        except ValueError as err:
            raise self.error(f"cudaobject: {rel}: {err}") from err
        block = nodes.literal_block(func.text, func.text)
        block["language"] = "cuda"
        block["linenos"] = True
        block["highlight_args"] = {"linenostart": func.first_line}
        self.set_source_info(block)
        caption = self.options.get("caption", f"{Path(rel).name}: {name}")
        container = nodes.container("", literal_block=True, classes=["literal-block-wrapper"])
        parsed, _ = self.state.inline_text(caption, self.lineno)
        cap = nodes.caption(caption, "", *parsed)
        self.set_source_info(cap)
        container += cap
        container += block
        return [container]


def setup(app):
    app.add_directive("cudaobject", CudaObject)
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
