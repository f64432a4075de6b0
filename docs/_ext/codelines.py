"""Each line of a numbered code block in its own element, so that a line too long for its
pane wraps under itself (docs/_static/twinsph.css indents the continuation past the line
numbers) instead of running back to the pane's left edge.

Pygments' HTML formatter does this with its `linespans` option: every line becomes
`<span id="PREFIX-N">` with N the line's number in its file. The prefix counts the numbered
blocks of a page (`code1`, `code2`, ...), so the ids are unique on the page and a line of a
shown function can be linked to (`steps/04-forces.html#code3-71`).
"""

from __future__ import annotations

from docutils import nodes


def add_line_spans(app, doctree, docname) -> None:
    if app.builder.format != "html":
        return
    count = 0
    for block in doctree.findall(nodes.literal_block):
        if not block.get("linenos"):
            continue
        count += 1
        block.setdefault("highlight_args", {})["linespans"] = f"code{count}"


def setup(app):
    app.connect("doctree-resolved", add_line_spans)
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
