"""The built documentation site in a real browser (Playwright driving Debian's
Chromium, over HTTP from a local server): the home page, search finding
"certificate", every tutorial rendering its code and figures, no console error on any
page, and no 404 among the site's own links. Screenshots of the home page and of a
tutorial (QLEARN_SCREENSHOTS=DIR keeps them; docs/screenshots/ holds the shipped ones)."""

from __future__ import annotations

import functools
import threading
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import urljoin, urlsplit

import pytest

from browser import CHROMIUM, FLAGS, need_chromium, screenshot

need_chromium()

from playwright.sync_api import sync_playwright  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
TUTORIALS = sorted(p.stem for p in (ROOT / "docs" / "tutorials").glob("*.md"))


class _Quiet(SimpleHTTPRequestHandler):
    def log_message(self, *args):  # the suite's output is not the server's log
        pass


@pytest.fixture(scope="session")
def docs_server(docs_site):
    handler = functools.partial(_Quiet, directory=str(docs_site))
    httpd = ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}/"
    httpd.shutdown()


@pytest.fixture(scope="module")
def browser_page(docs_server, docs_site, tmp_path_factory):
    """One Chromium tab; every console error, page error and failed request it meets.
    Module-scoped: Playwright's sync API holds an event loop while it is open, and the
    page's browser tests may run next on the same pytest-xdist worker."""
    profile = tmp_path_factory.mktemp("chromium-docs")
    with sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(profile), executable_path=CHROMIUM, args=FLAGS, headless=True,
            viewport={"width": 1300, "height": 900},
        )  # fmt: skip
        tab = context.new_page()
        tab.problems = []
        tab.on("console", lambda m: m.type == "error" and tab.problems.append(f"console: {m.text}"))
        tab.on("pageerror", lambda e: tab.problems.append(f"page error: {e}"))
        tab.on(
            "response",
            lambda r: r.status >= 400 and tab.problems.append(f"{r.status}: {r.url}"),
        )
        yield tab
        context.close()


def visit(page, url, *, settle=True):
    """Open ``url`` with the problems cleared; ``settle``: also wait until the network
    is quiet (the search index, the pictures), half a second more a page."""
    page.problems.clear()
    page.goto(url, wait_until="load")
    if settle:
        page.wait_for_load_state("networkidle")
    return page


def images_loaded(page):
    return page.evaluate(
        "[...document.querySelectorAll('article img')].map(i => [i.src, i.naturalWidth])"
    )


def test_the_home_page(browser_page, docs_server, tmp_path):
    page = visit(browser_page, docs_server)
    assert "qlearn" in page.title()
    assert page.locator("article h1").first.inner_text().strip("¶ \n") == "qlearn"
    assert page.locator("article pre code").count() >= 1  # the five lines
    pictures = images_loaded(page)
    assert pictures and all(width > 0 for _, width in pictures), pictures
    assert page.locator("nav.md-nav--primary a[href*='tutorials/']").count() >= 10
    assert page.problems == []
    assert screenshot(page, "docs_home.png", tmp_path).stat().st_size > 20_000


def test_search_finds_the_certificate(browser_page, docs_server):
    page = visit(browser_page, docs_server)
    page.wait_for_function("document.querySelector('.md-search__input') !== null")
    page.keyboard.press("s")  # material's shortcut: open search, focus its input
    page.locator("input.md-search__input").press_sequentially("certificate", delay=20)
    results = page.locator(".md-search-result__item a")
    results.first.wait_for(timeout=15_000)
    hrefs = [results.nth(i).get_attribute("href") for i in range(results.count())]
    assert any("getting-started/" in h for h in hrefs), hrefs
    assert any("tutorials/taxi/" in h for h in hrefs), hrefs
    assert page.problems == []


@pytest.mark.parametrize("tutorial", TUTORIALS)
def test_a_tutorial_renders_its_code_and_figures(browser_page, docs_server, tutorial, tmp_path):
    page = visit(browser_page, urljoin(docs_server, f"tutorials/{tutorial}/"))
    code = page.locator("article div.highlight pre code")
    assert code.count() >= 1
    assert page.locator("article div.highlight pre code span").count() > 10  # highlighted
    source = (ROOT / "docs" / "tutorials" / f"{tutorial}.md").read_text()
    pictures = images_loaded(page)
    assert len(pictures) == source.count("![")
    assert all(width > 0 for _, width in pictures), pictures
    assert page.problems == []
    if tutorial == "slip-grid":
        screenshot(page, "docs_tutorial.png", tmp_path)


def _own_links(page, base):
    hrefs = page.evaluate(
        "[...document.querySelectorAll('a[href], img[src], link[href], script[src]')]"
        ".map(e => e.href || e.src)"
    )
    host = urlsplit(base).netloc
    return {h.split("#")[0] for h in hrefs if urlsplit(h).netloc == host}


def test_no_page_has_a_console_error_nor_a_broken_link(browser_page, docs_server):
    pages, seen, broken, problems = [docs_server], set(), [], []
    while pages:
        url = pages.pop()
        if url in seen:
            continue
        seen.add(url)
        page = visit(browser_page, url, settle=False)
        problems += [f"{url}: {p}" for p in page.problems]
        for link in _own_links(page, docs_server) - seen:
            if link.endswith("/") or link.endswith(".html"):
                pages.append(link)
            else:
                seen.add(link)
                response = page.request.get(link)
                if response.status != 200:
                    broken.append(f"{url} -> {link}: {response.status}")
    every = {
        urljoin(
            docs_server,
            "" if p.stem == "index" else f"{p.relative_to(ROOT / 'docs').with_suffix('')}/",
        )
        for p in (ROOT / "docs").rglob("*.md")
    }
    assert every <= seen  # every page reached by following links from the home page
    assert broken == [] and problems == []
