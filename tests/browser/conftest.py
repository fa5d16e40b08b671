"""Headless Chromium (Debian's /usr/bin/chromium) driven by Playwright, for the viewer's pages.

Playwright's own browser download is never used: ``executable_path`` points at the system
Chromium, with a fresh profile per session. Tests skip only when that executable is missing,
with the one line ``make test`` prints (what to run; ``chromium_setup.py`` beside this file);
``make test`` installs it itself when it runs as root with apt.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from chromium_setup import CHROMIUM, missing_reason

CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
VIEWPORT = {"width": 640, "height": 480}


def _require_chromium() -> None:
    reason = missing_reason()
    if reason is not None:
        pytest.skip(reason)


@pytest.fixture(scope="session")
def playwright_driver():
    _require_chromium()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        yield p


def _launch(playwright_driver, profile, offline: bool):
    return playwright_driver.chromium.launch_persistent_context(
        str(profile),
        executable_path=CHROMIUM,
        args=CHROMIUM_ARGS,
        headless=True,
        viewport=VIEWPORT,
        offline=offline,
    )


@pytest.fixture(scope="module")
def offline_browser(playwright_driver, tmp_path_factory):
    """A browser context with the network switched off (for the exported HTML files)."""
    context = _launch(playwright_driver, tmp_path_factory.mktemp("chromium-offline"), True)
    yield context
    context.close()


@pytest.fixture(scope="module")
def online_browser(playwright_driver, tmp_path_factory):
    """A browser context that may reach 127.0.0.1 (for the live meshcat server)."""
    context = _launch(playwright_driver, tmp_path_factory.mktemp("chromium-online"), False)
    yield context
    context.close()


class Page:
    """A page with the errors and network requests it made recorded."""

    def __init__(self, context) -> None:
        self.page = context.new_page()
        self.errors: list[str] = []
        self.requests: list[str] = []
        self.page.on("pageerror", lambda exc: self.errors.append(str(exc)))
        self.page.on("request", lambda req: self.requests.append(req.url))

    def open(self, url: str, timeout_ms: float = 20000) -> None:
        self.page.goto(url)
        self.page.wait_for_function("typeof viewer !== 'undefined'", timeout=timeout_ms)

    def wait_for_meshes(self, path: list[str], count: int, timeout_ms: float = 20000) -> None:
        """Wait until ``count`` meshes hang under the scene-tree node ``path``."""
        self.page.wait_for_function(
            f"() => window.holoforceTest.meshCount({path!r}) >= {count}", timeout=timeout_ms
        )

    def install_helpers(self) -> None:
        """JS helpers on the page's real meshcat viewer object (read-only lookups)."""
        self.page.evaluate(_HELPERS)

    def evaluate(self, js: str, arg=None):
        return self.page.evaluate(js, arg)

    def rendered(self) -> None:
        """Wait for two animation frames, so the last change is on the canvas."""
        self.page.evaluate(
            "() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))"
        )

    def screenshot(self) -> np.ndarray:
        from PIL import Image

        png = self.page.screenshot()
        return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)

    def close(self) -> None:
        self.page.close()


# Lookups that never create scene-tree nodes (SceneNode.find would).
_HELPERS = """
() => {
  function node(path) {
    let n = viewer.scene_tree;
    for (const name of path) {
      n = n.children[name];
      if (n === undefined) return null;
    }
    return n;
  }
  window.holoforceTest = {
    node: node,
    meshCount: function (path) {
      const n = node(path);
      if (n === null) return 0;
      let c = 0;
      n.object.traverse(o => { if (o.isMesh && o.geometry) c++; });
      return c;
    },
    position: function (path) {
      const n = node(path);
      return n === null ? null : n.object.position.toArray();
    },
    seek: function (tau) {
      viewer.animator.pause();
      viewer.animator.seek(tau);
    },
  };
}
"""


@pytest.fixture
def new_page():
    pages = []

    def make(context) -> Page:
        page = Page(context)
        pages.append(page)
        return page

    yield make
    for page in pages:
        page.close()


def changed_pixels(a: np.ndarray, b: np.ndarray, threshold: int = 30) -> np.ndarray:
    """Mask of the pixels whose colour differs by more than ``threshold`` (sum over RGB)."""
    return np.abs(a - b).sum(axis=2) > threshold


def make_paper_log(samples: int = 61, duration: float = 2.0):
    """A run of the paper's arm on its true wall (q2 = ψ(q1, t)) with the meta a run writes
    (its scenario, from which the view rebuilds the robot and the constraints)."""
    from synthetic_log import paper_log  # tests/synthetic_log.py

    from holoforce.simulation import build_simulation

    constraint = build_simulation("paper_two_link").constraint
    return paper_log(
        constraint, samples, duration, meta={"partition": {"q1": [0], "q2": [1]}}
    )


@pytest.fixture(scope="session")
def paper_log():
    """The paper's arm on its wall for 2 s (see :func:`make_paper_log`)."""
    return make_paper_log()


@pytest.fixture(scope="session")
def pixel_diff():
    """:func:`changed_pixels`, for the tests."""
    return changed_pixels
