"""The 3-D view of a run on the MuJoCo engine with lift-offs: the measured force arrow goes away.

The run: the paper's example on MuJoCo asked for λd = 1 N. The start is 4.5 cm off the
nominal wall; the law's transient would pull on a bilateral wall, a unilateral one cannot, so
the tool leaves the wall and comes back (here: first contact ≈ 0.51 s, a lift-off of ≈ 0.2 s,
then contact from ≈ 0.81 s). Its recorded ``view.html`` is opened in Chromium; at every frame of
the animation, the measured force arrow is visible exactly where the log says the tool
touches, and drawn (it changes the picture) in a contact frame.
"""

from __future__ import annotations

import numpy as np
import pytest

from holoforce.outputs.items import DESIRED_FORCE_PATH, FORCE_PATH
from holoforce.outputs.rebuild import scene_from_log
from holoforce.outputs.recording import write_html

pytestmark = pytest.mark.browser

FPS = 15
MEASURED = ["meshcat", *FORCE_PATH.split("/")]
DESIRED = ["meshcat", *DESIRED_FORCE_PATH.split("/")]


@pytest.fixture(scope="module")
def lift_off_log():
    import warnings

    from holoforce.simulation import build_simulation

    overrides = {"plant.engine": "mujoco", "simulation.duration": 1.2, "desired.lambda": 1.0}
    with warnings.catch_warnings():  # the start is projected onto the true wall
        warnings.simplefilter("ignore")
        log = build_simulation("paper_two_link", overrides=overrides).run()
    return log


@pytest.fixture(scope="module")
def view(lift_off_log, tmp_path_factory):
    return write_html(lift_off_log, tmp_path_factory.mktemp("lift") / "view.html", fps=FPS)


def _touching_runs(contact: np.ndarray) -> list[tuple[int, int, bool]]:
    """(first, last, touching) of each run of equal contact state."""
    edges = np.flatnonzero(np.diff(contact)) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges, [len(contact)]]) - 1
    return [(int(a), int(b), bool(contact[a])) for a, b in zip(starts, ends, strict=True)]


def test_the_run_lifts_off_between_contacts(lift_off_log):
    contact = lift_off_log.extra["contact"][:, 0] > 0.5
    runs = _touching_runs(contact)
    t = lift_off_log.t
    # off, then on, ..., with a lift-off of at least 0.1 s after the first contact, and a
    # contact span of at least 0.2 s at the end: frames at 15 fps fall in both
    gaps = [t[b] - t[a] for a, b, on in runs[1:] if not on]
    assert not runs[0][2] and runs[-1][2] and max(gaps) > 0.1
    assert t[runs[-1][1]] - t[runs[-1][0]] > 0.2
    # the log's λ is zero exactly where the tool does not touch
    assert np.all(lift_off_log.lam[~contact] == 0.0) and np.all(lift_off_log.lam[contact] > 0)


def test_the_measured_arrow_is_hidden_in_every_lift_off_frame(
    offline_browser, new_page, view, lift_off_log
):
    scene = scene_from_log(lift_off_log)
    page = new_page(offline_browser)
    page.open(view.as_uri())
    page.install_helpers()
    page.page.wait_for_function("window.holoforce && window.holoforce.ready === true")
    seen, expected = [], []
    for t in scene.frame_times(FPS):
        # a quarter frame after the key: the visibility track is discrete (the last key ≤ τ)
        page.evaluate(f"window.holoforceTest.seek({t - scene.t0 + 0.25 / FPS})")
        seen.append(
            page.evaluate(
                "([m, d]) => [window.holoforceTest.node(m).object.visible,"
                " window.holoforceTest.node(d).object.visible]",
                [MEASURED, DESIRED],
            )
        )
        expected.append(scene.touching(t))
    measured = [m for m, _ in seen]
    assert measured == expected
    assert True in measured and False in measured
    assert all(d for _, d in seen)  # λd is always drawn
    assert page.errors == []


def test_the_arrow_is_drawn_in_a_contact_frame(offline_browser, new_page, view, pixel_diff):
    page = new_page(offline_browser)
    page.open(view.as_uri())
    page.install_helpers()
    page.page.wait_for_function("window.holoforce && window.holoforce.ready === true")
    page.evaluate("window.holoforceTest.seek(1.1)")  # in contact from ≈ 0.81 s
    page.rendered()
    assert page.evaluate("(m) => window.holoforceTest.node(m).object.visible", MEASURED)
    shown = page.screenshot()
    page.evaluate(
        "(m) => { window.holoforceTest.node(m).object.visible = false; viewer.set_dirty(); }",
        MEASURED,
    )
    page.rendered()
    hidden = page.screenshot()
    assert pixel_diff(shown, hidden).sum() > 20  # the arrow covers pixels: not zero length
    assert page.errors == []
