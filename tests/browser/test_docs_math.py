"""The documentation's mathematics typeset in a real browser, offline.

The site is built (``mkdocs build --strict``: the ``site`` fixture of tests/conftest.py) and
the theory page is opened from disk in headless Chromium with the network off: MathJax,
served from the site (docs/hooks.py), must typeset every formula, report no TeX error, and
leave no delimiter (``$$``, ``\\(``, ``\\begin{``) as text. The page's screenshot is kept
with the test's files.
"""

from __future__ import annotations

from pathlib import Path

import pytest

pytestmark = pytest.mark.browser

#: Formulas the theory page has at least (the law's equations (1)–(25) and the inline symbols).
MIN_FORMULAS = 200

#: The equation tags the page must show, typeset.
TAGS = ("(9)", "(10)", "(13)", "(22)")


def typeset(context, new_page, page: Path):
    """The page opened offline and typeset; (page, visible text outside code)."""
    view = new_page(context)
    view.page.goto(page.as_uri())
    view.page.wait_for_function(
        "window.MathJax && MathJax.startup && MathJax.startup.promise", timeout=20000
    )
    view.page.evaluate("() => MathJax.startup.promise")
    text = view.evaluate(
        """() => {
            const body = document.querySelector('[role=main], .col-md-9, body').cloneNode(true);
            body.querySelectorAll('pre, code, mjx-container').forEach(e => e.remove());
            return body.innerText;
        }"""
    )
    return view, text


def test_the_theory_page_is_typeset_offline(site, offline_browser, new_page, tmp_path):
    view, text = typeset(offline_browser, new_page, site / "theory" / "index.html")
    formulas = view.evaluate("() => document.querySelectorAll('mjx-container').length")
    tex_errors = view.evaluate(
        """() => Array.from(document.querySelectorAll('[data-mml-node=merror]'))
                 .map(e => e.closest('mjx-container').getAttribute('aria-label')
                           || e.textContent)"""
    )
    svg = view.evaluate("() => document.querySelectorAll('mjx-container > svg').length")
    assert formulas >= MIN_FORMULAS, f"only {formulas} formulas typeset"
    assert svg == formulas, "every formula should be an SVG"
    assert not tex_errors, f"TeX errors on the theory page: {tex_errors[:5]}"
    for raw in ("$$", "\\(", "\\)", "\\[", "\\begin{", "\\end{", "\\tag"):
        assert raw not in text, f"{raw!r} left as text on the theory page"
    # the search index's Web Worker cannot start from file:// (a served site has it)
    errors = [e for e in view.errors if "Worker" not in e]
    assert not errors, errors
    outside = [u for u in view.requests if not u.startswith("file://")]
    assert not outside, f"the page asked the network for {outside}"
    tags = view.evaluate(
        """() => Array.from(document.querySelectorAll('mjx-container[display=true]'))
                 .map(e => e.querySelector('mjx-labels, [data-mml-node=mlabeledtr]') ? 1 : 0)
                 .reduce((a, b) => a + b, 0)"""
    )
    assert tags >= len(TAGS), f"only {tags} numbered displays"
    view.page.set_viewport_size({"width": 1000, "height": 1400})
    view.page.locator("#eq-9").scroll_into_view_if_needed()
    view.page.screenshot(path=str(tmp_path / "theory.png"))
    assert (tmp_path / "theory.png").stat().st_size > 20000
