"""Finding one CUDA function in its source file by name (no Sphinx needed: the `cudaobject`
directive and tests/test_docs.py both use it).

`find_cuda_function(text, name)` returns the `__global__` or `__device__` function `name`:
the declaration up to the brace that closes its body, found by brace matching that skips
comments, strings and character literals, with the `//` comment block right above it (up to
a `// -----` section rule). A name that is not defined, or defined more than once, is a
ValueError.
"""

from __future__ import annotations

import re
from typing import NamedTuple

_SECTION_RULE = re.compile(r"^\s*//\s*-{5,}")


class CudaFunction(NamedTuple):
    name: str
    first_line: int  # 1-based, the first line shown (comment block included)
    last_line: int  # 1-based, the line of the closing brace
    text: str


def _code_mask(text: str) -> list[bool]:
    """True at each character that is code: not inside a comment, string or char literal."""
    mask = [True] * len(text)
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            end = text.find("\n", i)
            end = n if end < 0 else end
        elif text.startswith("/*", i):
            end = text.find("*/", i + 2)
            end = n if end < 0 else end + 2
        elif c in "\"'":
            end = i + 1
            while end < n and text[end] != c:
                end += 2 if text[end] == "\\" else 1
            end = min(n, end + 1)
        else:
            i += 1
            continue
        for k in range(i, end):
            mask[k] = False
        i = end
    return mask


def _declarations(text: str, name: str, mask: list[bool]) -> list[re.Match]:
    """Matches of `__global__ ... name(` / `__device__ ... name(` that lie in code."""
    pattern = re.compile(r"\b(__global__|__device__)\b[^;{}()]*?\b" + re.escape(name) + r"\s*\(")
    return [m for m in pattern.finditer(text) if mask[m.start()] and mask[m.end() - 1]]


def find_cuda_function(text: str, name: str, with_comment: bool = True) -> CudaFunction:
    """The definition of the `__global__`/`__device__` function `name` in CUDA source `text`.

    Raises ValueError if `name` is not defined there, is defined more than once, or its
    braces do not close.
    """
    mask = _code_mask(text)
    found = _declarations(text, name, mask)
    if not found:
        raise ValueError(f"no __global__ or __device__ function named {name!r}")
    if len(found) > 1:
        lines = [text.count("\n", 0, m.start()) + 1 for m in found]
        raise ValueError(f"function {name!r} is defined {len(found)} times (lines {lines})")
    match = found[0]
    # the parameter list: from the '(' that ends the match to its closing ')'
    i, depth = match.end() - 1, 0
    while i < len(text):
        if mask[i]:
            if text[i] == "(":
                depth += 1
            elif text[i] == ")":
                depth -= 1
                if depth == 0:
                    break
        i += 1
    # the body: the first '{' after the parameters, to the '}' that balances it
    depth, body_started = 0, False
    while i < len(text):
        if mask[i]:
            if text[i] == ";" and not body_started:
                raise ValueError(f"{name!r} is only declared here, not defined")
            if text[i] == "{":
                depth += 1
                body_started = True
            elif text[i] == "}":
                depth -= 1
                if body_started and depth == 0:
                    break
        i += 1
    else:
        raise ValueError(f"the body of {name!r} has no closing brace")
    start = text.rfind("\n", 0, match.start()) + 1
    lines = text.splitlines()
    first = text.count("\n", 0, start)  # 0-based line of the declaration
    last = text.count("\n", 0, i)  # 0-based line of the closing brace
    if with_comment:  # the comment block right above, up to a "// -----" section rule
        while (first > 0 and lines[first - 1].lstrip().startswith("//")
               and not _SECTION_RULE.match(lines[first - 1])):
            first -= 1
    return CudaFunction(name, first + 1, last + 1, "\n".join(lines[first:last + 1]))
