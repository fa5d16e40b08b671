"""Rebuilding a run from its log: a log is data, so the code its scenario names is not run
unless trusted (#29 defect 1)."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from holoforce.cli import main
from holoforce.exceptions import UntrustedCodeError
from holoforce.outputs.rebuild import scene_from_log, simulation_of
from holoforce.scenario import Scenario
from holoforce.simulation import simulate
from holoforce.simulation.log import Log

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def ellipse_log(tmp_path_factory):
    """A short run of examples/paper_ellipse_python.toml (a python constraint), saved."""
    folder = tmp_path_factory.mktemp("ellipse")
    log = simulate(EXAMPLES / "paper_ellipse_python.toml", overrides={"simulation.duration": 0.05})
    return log, log.save(folder / "log.npz")


def test_a_log_made_in_this_process_rebuilds(ellipse_log):
    log, _ = ellipse_log
    assert simulation_of(log).constraint.true is not None


def test_a_loaded_log_that_names_code_is_refused_naming_the_file(ellipse_log):
    _, path = ellipse_log
    log = Log.load(path)
    factory = f"{(EXAMPLES / 'paper_ellipse.py').resolve()}:ellipse"
    for rebuild in (lambda: scene_from_log(log), lambda: simulation_of(log),
                    lambda: Scenario.from_log(log)):  # fmt: skip
        with pytest.raises(UntrustedCodeError, match="--trust-code") as info:
            rebuild()
        assert factory in str(info.value)
    assert Scenario.from_log(log, trust_code=True).constraint.definition["kind"] == "python"
    scene = scene_from_log(Log.load(path, trust_code=True))
    assert scene.true_constraint is not None


def test_a_hand_edited_log_naming_code_never_imports_it(ellipse_log, tmp_path):
    """A log sent by someone else names a factory that would write a file when imported."""
    _, path = ellipse_log
    marker = tmp_path / "ran"
    evil = tmp_path / "evil.py"
    evil.write_text(f"open({str(marker)!r}, 'w').write('x')\ndef make(robot): pass\n")
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["meta_json"]))
    meta["scenario"]["constraint"]["factory"] = f"{evil}:make"
    arrays["meta_json"] = np.array(json.dumps(meta))
    np.savez(tmp_path / "log.npz", **arrays)
    log = Log.load(tmp_path / "log.npz")
    with pytest.raises(UntrustedCodeError, match=str(evil)):
        scene_from_log(log)
    assert not marker.exists()


def test_holoforce_view_asks_for_trust_code(ellipse_log, tmp_path, capsys):
    _, path = ellipse_log
    html = tmp_path / "view.html"
    assert main(["view", str(path), "--html", str(html)]) == 2
    err = capsys.readouterr().err
    assert "paper_ellipse.py:ellipse" in err and "--trust-code" in err and not html.exists()
    assert main(["view", str(path), "--html", str(html), "--trust-code"]) == 0
    assert html.stat().st_size > 1000


def test_a_log_of_built_in_kinds_rebuilds_without_trust(tmp_path):
    log = simulate(overrides={"simulation.duration": 0.02})
    back = Log.load(log.save(tmp_path / "log.npz"))
    assert not back.trust_code
    assert scene_from_log(back).true_constraint is not None


def test_a_named_python_definition_is_found_without_importing_it(tmp_path):
    """The factory of a named constraint TOML (kind python), as the log's scenario names it."""
    from types import SimpleNamespace

    marker = tmp_path / "ran"
    (tmp_path / "phi.py").write_text(f"open({str(marker)!r}, 'w')\ndef make(robot): pass\n")
    (tmp_path / "mine.toml").write_text('kind = "python"\nfactory = "phi.py:make"\n')
    table = {"robot": {"model": "paper_two_link"}, "constraint": {"name": "mine.toml"}}
    log = SimpleNamespace(meta={"scenario": table, "scenario_base_dir": str(tmp_path)})
    with pytest.raises(UntrustedCodeError, match=re.escape(f"{tmp_path / 'phi.py'}:make")):
        Scenario.from_log(log)
    overridden = {**table, "constraint": {"name": "mine.toml",
                                          "overrides": {"factory": "other.py:f"}}}  # fmt: skip
    log = SimpleNamespace(meta={"scenario": overridden, "scenario_base_dir": str(tmp_path)})
    with pytest.raises(UntrustedCodeError, match=r"other\.py:f"):
        Scenario.from_log(log)
    assert not marker.exists()
