"""``holoforce examples``: the installed example scenarios and scripts, one line each."""

from __future__ import annotations

import pytest

from holoforce.cli import examples as cli_examples
from holoforce.cli import main
from holoforce.resources import data_dir
from holoforce.scenario import load_scenario


def test_every_installed_scenario_is_listed_by_the_name_run_takes(capsys):
    assert main(["examples"]) == 0
    out = capsys.readouterr().out
    lines = {line.split()[0]: line for line in out.splitlines() if line.startswith("  ")}
    folder = data_dir("examples")
    stems = sorted(p.stem for p in folder.glob("*.toml"))
    assert stems and set(stems) <= set(lines)
    for stem in stems:
        assert len(lines[stem].split(None, 1)) == 2, f"{stem} has no description"
        assert load_scenario(stem).info.name  # the listed name is what `holoforce run` takes
    assert "tutorial.ipynb" in lines and str(folder) in out


def test_the_listing_reads_the_folder_it_is_given(tmp_path):
    (tmp_path / "mine.toml").write_text("# mine: a scenario of my own. More text.\n[scenario]\n")
    (tmp_path / "described.toml").write_text('[scenario]\ndescription = "Said here."\n')
    (tmp_path / "tool.py").write_text('"""Does a thing.\n\nDetails."""\n')
    text = cli_examples.listing(tmp_path)
    assert "  mine" in text and "a scenario of my own" in text and "More text" not in text
    assert "Said here" in text and "Does a thing" in text and "Details" not in text


def test_run_help_points_to_it(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    assert "holoforce examples" in capsys.readouterr().out
