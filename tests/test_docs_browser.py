"""The built docs in a real browser, with no network: every equation is typeset and no code
pane that shows a function scrolls sideways.

Each page of the HTML site is opened in headless Chromium (the system's package, driven by
Selenium through the system's chromedriver), served from 127.0.0.1, with every other host
unreachable, at a 1400 x 900 viewport and at a wide one (2560 x 1440). A page fails if

- an equation is left as TeX: a `.math` element without MathJax (or KaTeX) output in it, or a
  TeX delimiter (`\\(`, `\\[`, `$$`) or control word (`\\frac`) in the page's text outside code;
- a code pane of a shown function (a captioned `literalinclude` or `cudaobject`, or any code
  in the columns of a grid: the paired reference | GPU panes) is wider inside than its box
  (scrollWidth > clientWidth), or its box holds fewer than 100 characters of its font a line;
- at the wide viewport, the two panes of a pair do not sit side by side.

The site: the folder named by TWINSPH_DOCS_HTML (as built by
`python -m sphinx -W --keep-going -b html docs docs/_build/html`), else a fresh build into a
temporary folder (1-3 minutes). Marked `slow` and `docs`: the quick test command leaves it out.
Without Chromium, chromedriver or Selenium the tests skip and say which is missing
(Debian: `apt-get install chromium chromium-driver`; `pip install '.[docs]'`).
"""

from __future__ import annotations

import functools
import http.server
import os
import re
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import pytest

pytestmark = [pytest.mark.slow, pytest.mark.docs]

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(p.relative_to(DOCS).with_suffix(".html").as_posix() for p in DOCS.rglob("*.md")
               if not {"_build", "figures"} & set(p.relative_to(DOCS).parts))
STEP_PAGES = [p for p in PAGES if p.startswith("steps/")]

NARROW = (1400, 900)  # the width the layout must serve without sideways scrolling
WIDE = (2560, 1440)  # a wide screen: the paired panes side by side
MIN_COLUMNS = 100  # characters a code pane must hold on one line (ruff's line length)

# TeX that a reader must never see: the delimiters Sphinx writes around math, and control words
RAW_TEX = re.compile(r"\\\(|\\\)|\\\[|\\\]|\$\$|\\[A-Za-z]{2,}")


def _first_program(*names: str) -> str | None:
    return next((found for name in names if (found := shutil.which(name))), None)


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The built HTML site: TWINSPH_DOCS_HTML if set, else a fresh build."""
    given = os.environ.get("TWINSPH_DOCS_HTML")
    if given:
        path = Path(given).resolve()
        if not (path / "index.html").is_file():
            pytest.fail(f"TWINSPH_DOCS_HTML={given!r} holds no index.html; build the site "
                        "there first, or unset it to build one")
        return path
    for module in ("sphinx", "myst_parser", "furo", "sphinx_design"):
        pytest.importorskip(module, reason=f"building the docs needs {module} (pip install "
                            "'.[docs]')")
    out = tmp_path_factory.mktemp("html")
    build = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
         str(DOCS), str(out)], cwd=ROOT, capture_output=True, text=True)
    if build.returncode != 0:
        pytest.fail(f"the docs build failed:\n{build.stdout[-3000:]}\n{build.stderr[-3000:]}")
    return out


@pytest.fixture(scope="module")
def server(site: Path):
    """The site over HTTP on 127.0.0.1 (a free port), as a reader's local server serves it."""
    handler = functools.partial(_QuietHandler, directory=str(site))
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()
    httpd.server_close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format, *args):  # noqa: A002 - the base class's name
        pass


@pytest.fixture(scope="module")
def browser():
    """Headless Chromium with no network but 127.0.0.1: every other host fails to resolve,
    and any request that would still go out meets a proxy that is not there."""
    webdriver = pytest.importorskip("selenium.webdriver",
                                    reason="the browser tests need selenium (pip install "
                                    "'.[docs]')")
    chromium = _first_program("chromium", "chromium-browser", "google-chrome")
    if chromium is None:
        pytest.skip("no Chromium on PATH (Debian: apt-get install chromium)")
    chromedriver = _first_program("chromedriver")
    if chromedriver is None:
        pytest.skip("no chromedriver on PATH (Debian: apt-get install chromium-driver)")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",
                "--proxy-server=http://127.0.0.1:9", "--proxy-bypass-list=127.0.0.1",
                f"--window-size={NARROW[0]},{NARROW[1]}"):
        options.add_argument(arg)
    driver = webdriver.Chrome(service=Service(executable_path=chromedriver), options=options)
    driver.set_script_timeout(30)
    yield driver
    driver.quit()


def _viewport(driver, size: tuple[int, int]) -> None:
    """The page's viewport exactly `size` CSS pixels, whatever the window's frame."""
    driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {
        "width": size[0], "height": size[1], "deviceScaleFactor": 1, "mobile": False})


# Waits for MathJax to finish the page (or to be absent for 10 s); returns how it ended.
_WAIT_FOR_MATH = """
const done = arguments[arguments.length - 1];
if (!document.querySelector('.math')) { done('no math'); return; }
const start = Date.now();
(function wait() {
  if (window.MathJax && MathJax.startup && MathJax.startup.promise) {
    MathJax.startup.promise.then(() => done('typeset'), (e) => done('error: ' + e));
  } else if (document.querySelector('.katex')) {
    done('katex');
  } else if (Date.now() - start > 10000) {
    done('no MathJax after 10 s');
  } else { setTimeout(wait, 100); }
})();
"""

# The equations left without typeset output, and the page's text outside code and math output.
_MATH_REPORT = """
const article = document.querySelector('article') || document.body;
const unrendered = [...article.querySelectorAll('.math')]
  .filter((m) => !m.querySelector('mjx-container, .katex'))
  .map((m) => m.textContent.trim().slice(0, 70));
const clone = article.cloneNode(true);
clone.querySelectorAll('pre, code, script, style, .highlight').forEach((e) => e.remove());
return {count: article.querySelectorAll('.math').length, unrendered: unrendered,
        text: clone.textContent};
"""

# Every code pane of a shown function: its box, its content, and the width of MIN_COLUMNS
# characters in its own font.
_PANES = """
const columns = arguments[0];
const panes = [...document.querySelectorAll(
  'article .sd-col pre, article .literal-block-wrapper pre')];
return panes.map((pre) => {
  const style = getComputedStyle(pre);
  const probe = document.createElement('span');
  probe.textContent = '0'.repeat(columns);
  probe.style.whiteSpace = 'pre';
  pre.appendChild(probe);
  const needed = probe.getBoundingClientRect().width;
  probe.remove();
  const inner = pre.clientWidth - parseFloat(style.paddingLeft) - parseFloat(style.paddingRight);
  const wrapper = pre.closest('.literal-block-wrapper');
  const caption = wrapper && wrapper.querySelector('.caption-text');
  const column = pre.closest('.sd-col');
  return {name: caption ? caption.textContent.trim() : pre.textContent.trim().slice(0, 40),
          scroll: pre.scrollWidth, client: pre.clientWidth, inner: inner, needed: needed,
          paired: column !== null,
          left: column ? column.getBoundingClientRect().left : null,
          top: column ? column.getBoundingClientRect().top : null,
          row: column ? [...column.parentElement.children].indexOf(column) : null};
});
"""


def _open(driver, url: str, size: tuple[int, int]) -> str:
    _viewport(driver, size)
    driver.get(url)
    return driver.execute_async_script(_WAIT_FOR_MATH)


def test_the_site_loads_no_script_or_style_from_the_network(site):
    """Every script and stylesheet of every built page is a file of the site (math included)."""
    remote = re.compile(r"<(?:script|link)\b[^>]*\b(?:src|href)=\"(?:https?:)?//[^\"]*\"[^>]*>")
    found = {}
    for page in sorted(site.rglob("*.html")):
        for tag in remote.findall(page.read_text(errors="replace")):
            if "<link" in tag and "stylesheet" not in tag and "preload" not in tag:
                continue  # a plain hyperlink-like <link> (canonical, ...) loads nothing
            found.setdefault(page.relative_to(site).as_posix(), []).append(tag)
    assert not found, f"pages that load from the network: {found}"
    assert any((site / "_static").rglob("tex-chtml*.js")) or any(
        (site / "_static").rglob("katex*.js")), "no MathJax or KaTeX among the site's files"


@pytest.mark.parametrize("page", PAGES)
def test_every_equation_is_typeset_offline(browser, server, page):
    state = _open(browser, f"{server}/{page}", NARROW)
    report = browser.execute_script(_MATH_REPORT)
    raw = sorted({m.group(0) for m in RAW_TEX.finditer(report["text"])})
    context = [report["text"][max(m.start() - 30, 0):m.end() + 30].replace("\n", " ")
               for m in list(RAW_TEX.finditer(report["text"]))[:3]]
    assert not report["unrendered"] and not raw, (
        f"{page}: math {state}; {len(report['unrendered'])} of {report['count']} equations "
        f"left as TeX, e.g. {report['unrendered'][:3]}; raw TeX in the text: {raw[:8]} "
        f"({context[:1]})")


def test_the_step_pages_have_equations_to_check(site):
    """The typesetting test above would pass vacuously on pages without math: the steps have
    math, and Sphinx marks it for MathJax."""
    with_math = [p for p in STEP_PAGES if 'class="math' in (site / p).read_text()]
    assert len(with_math) >= len(STEP_PAGES) // 2, f"step pages with math: {with_math}"


@pytest.mark.parametrize("page", PAGES)
def test_no_shown_function_scrolls_sideways(browser, server, page):
    problems = []
    for size in (NARROW, WIDE):
        _open(browser, f"{server}/{page}", size)
        panes = browser.execute_script(_PANES, MIN_COLUMNS)
        for pane in panes:
            where = f"{size[0]} px, {pane['name']!r}"
            if pane["scroll"] > pane["client"] + 1:
                problems.append(f"{where}: scrolls ({pane['scroll']} px of content in a "
                                f"{pane['client']} px box)")
            if pane["inner"] + 1 < pane["needed"]:
                columns = MIN_COLUMNS * pane["inner"] / pane["needed"]
                problems.append(f"{where}: holds {columns:.0f} characters a line, "
                                f"not {MIN_COLUMNS}")
        paired = [p for p in panes if p["paired"]]
        if size == WIDE and paired:
            lefts = {round(p["left"]) for p in paired}
            if len(lefts) < 2:
                problems.append(f"{size[0]} px: the paired panes are stacked, not side by side")
    assert not problems, f"{page}: " + "; ".join(problems)
