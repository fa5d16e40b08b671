"""The manifest of a run folder: a forced run removes the files it lists, and nothing else."""

import json

from holoforce.outputs.manifest import MANIFEST, previous_files, remove_previous, write_manifest


def test_only_the_listed_plain_files_of_the_folder_are_removed(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    for name in ("log.npz", "force.svg", "notes.txt"):
        (run / name).write_text(name)
    write_manifest(run, [run / "log.npz", run / "force.svg", tmp_path / "elsewhere.txt"])
    assert json.loads((run / MANIFEST).read_text()) == {"files": ["force.svg", "log.npz"]}
    outside = tmp_path / "precious.txt"
    outside.write_text("keep")
    (run / "sub").mkdir()
    (run / "sub" / "x.png").write_text("keep")
    (run / "link.png").symlink_to(outside)
    # a hand-edited manifest naming paths out of the folder, a folder, a link and itself
    names = ["log.npz", "force.svg", "../precious.txt", "sub/x.png", "sub", "link.png", MANIFEST]
    (run / MANIFEST).write_text(json.dumps({"files": names}))
    assert sorted(p.name for p in remove_previous(run)) == ["force.svg", "log.npz"]
    assert sorted(p.name for p in run.iterdir()) == [MANIFEST, "link.png", "notes.txt", "sub"]
    assert outside.read_text() == "keep" and (run / "sub" / "x.png").is_file()


def test_without_a_manifest_the_known_names_are_the_previous_run(tmp_path):
    for name in ("tracking.pdf", "report.md", "notes.pdf", "tracking.jpg"):
        (tmp_path / name).write_text(name)
    assert sorted(p.name for p in previous_files(tmp_path)) == ["report.md", "tracking.pdf"]
    (tmp_path / MANIFEST).write_text("not json")  # unreadable: the known names too
    assert sorted(p.name for p in previous_files(tmp_path)) == ["report.md", "tracking.pdf"]
