"""The documentation: a strict mkdocs build, and every citation of it in the repository resolves.

* ``mkdocs build --strict`` (warnings are errors: broken links and anchors between pages, bad
  docstrings in the API reference) into a temporary folder;
* every ``docs/PAGE.md#anchor`` cited anywhere in the repository (docstrings, comments, TOML
  files, RFCs, the README, the report generator) names a page of docs/ and an anchor of it;
* every section of the old reconstruction notes (tests/doc_citations.py) has its anchor;
* no file cites a document the repository does not contain (the notes, the team's folder);
* every module of the package is in the API reference;
* no reST role (``:class:``, ``:meth:`` ...) prints literally in a built page, and the public
  API page documents the names users import (``hf.Robot``, ``hf.run`` ...).

The docs extra (mkdocs, mkdocstrings) is part of the test extra, so these tests fail, rather
than skip, when it is missing.
"""

from __future__ import annotations

import html.parser
import re
import subprocess
from pathlib import Path

from doc_citations import NOTES, SECTIONS

ROOT = Path(__file__).resolve().parent.parent

#: Folders never searched: tools' and runs' output, environments, caches.
SKIP_DIRS = {
    ".git", ".venv", "venv", ".ci", "site", "runs", "out", "build", "dist", "node_modules",
    "__pycache__", ".pytest_cache", ".ruff_cache", ".hypothesis",
}  # fmt: skip

#: Text files searched for citations.
TEXT_SUFFIXES = {".py", ".md", ".toml", ".txt", ".cfg", ".cff", ".yml", ".yaml", ".urdf", ""}

#: A citation of a docs page: docs/PAGE.md or docs/PAGE.md#anchor.
CITATION = re.compile(r"docs/((?:[\w-]+/)*[\w-]+\.md)(?:#([\w-]+))?")

#: Files that spell out citation patterns rather than cite.
TOOLS = {"tests/test_docs.py", "tests/doc_citations.py"}

#: Strings whose presence means a citation of something outside the repository.
FOREIGN = (NOTES, "../" + "shared", "shared/" + "paper")


class _Ids(html.parser.HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.ids: set[str] = set()

    def handle_starttag(self, tag, attrs) -> None:
        for name, value in attrs:
            if name == "id" and value:
                self.ids.add(value)


def page_ids(site: Path, page: str) -> set[str] | None:
    """The element ids of a built page (``guides/urdf.md`` → site/guides/urdf/index.html)."""
    stem = page[: -len(".md")]
    folder = stem.removesuffix("index").rstrip("/") if stem.split("/")[-1] == "index" else stem
    html_file = site / folder / "index.html"
    if not html_file.is_file():
        return None
    parser = _Ids()
    parser.feed(html_file.read_text(encoding="utf-8"))
    return parser.ids


def repository_files() -> list[Path]:
    """The repository's text files (tracked or new, never ignored), outside SKIP_DIRS."""
    try:
        listed = subprocess.run(
            ["git", "ls-files", "--cached", "--others", "--exclude-standard"],
            cwd=ROOT, capture_output=True, text=True, check=True,
        ).stdout.split("\n")  # fmt: skip
        paths = [ROOT / p for p in listed if p]
    except (OSError, subprocess.CalledProcessError):
        paths = [p for p in ROOT.rglob("*") if p.is_file()]
    return [
        p for p in paths
        if p.is_file() and p.suffix in TEXT_SUFFIXES
        and not SKIP_DIRS.intersection(p.relative_to(ROOT).parts[:-1])
    ]  # fmt: skip


def citations() -> list[tuple[str, str, str | None]]:
    """(file, page, anchor) of every docs citation outside docs/ itself."""
    found = []
    for path in repository_files():
        rel = path.relative_to(ROOT).as_posix()
        if rel.startswith("docs/") or rel in TOOLS:
            continue
        text = path.read_text(encoding="utf-8", errors="replace")
        found += [(rel, m.group(1), m.group(2)) for m in CITATION.finditer(text)]
    return found


def test_strict_build_writes_every_page(site):
    pages = ("index.md", "theory.md", "example.md", "reconstruction.md", "guides/urdf.md",
             "api/control.md", "rfc/index.md", "rfc/0007-validation.md", "changelog.md")
    for page in pages:
        assert page_ids(site, page) is not None, f"{page} was not built"


def test_every_cited_anchor_exists(site):
    cited = citations()
    assert len(cited) > 100, "the code cites the docs throughout; the search found too few"
    broken = []
    for rel, page, anchor in cited:
        ids = page_ids(site, page)
        if ids is None:
            broken.append(f"{rel}: docs/{page} is not a page of the documentation")
        elif anchor is not None and anchor not in ids:
            broken.append(f"{rel}: docs/{page} has no anchor #{anchor}")
    assert not broken, "\n".join(sorted(set(broken)))


def test_every_section_of_the_notes_has_its_anchor(site):
    for section, target in SECTIONS.items():
        page, _, anchor = target.removeprefix("docs/").partition("#")
        ids = page_ids(site, page)
        assert ids is not None and anchor in ids, f"{section} → {target} does not exist"


def test_no_file_cites_a_document_outside_the_repository():
    offenders = []
    for path in repository_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        for lineno, line in enumerate(text.splitlines(), 1):
            if any(s in line for s in FOREIGN):
                offenders.append(f"{path.relative_to(ROOT)}:{lineno}: {line.strip()}")
    assert not offenders, (
        "cite docs/ instead (python tests/doc_citations.py FILE rewrites the old form):\n"
        + "\n".join(offenders)
    )


def test_every_module_is_in_the_api_reference():
    documented = set()
    for page in (ROOT / "docs" / "api").glob("*.md"):
        documented |= set(re.findall(r"^::: ([\w.]+)", page.read_text(encoding="utf-8"), re.M))
    package = ROOT / "holoforce"
    modules = {
        ".".join(("holoforce", *p.relative_to(package).with_suffix("").parts))
        for p in package.rglob("*.py") if p.name != "__init__.py"
    }  # fmt: skip
    missing = sorted(modules - documented)
    assert not missing, f"modules missing from docs/api/*.md: {missing}"


#: A reST role as it would print when the renderer does not understand it (``:class:``).
LITERAL_ROLE = re.compile(r":(?:py:)?(?:class|meth|func|mod|data|attr|exc|obj|const):")

#: Code and preformatted text, where a page may quote a role on purpose.
CODE = re.compile(r"<(code|pre)\b.*?</\1>", re.S)


def test_no_rest_role_is_left_in_the_built_pages(site):
    """The docstrings' roles become cross-references (docs/griffe_roles.py), none prints as text."""
    found = {}
    for page in site.rglob("*.html"):
        text = CODE.sub("", page.read_text(encoding="utf-8"))
        hits = LITERAL_ROLE.findall(text)
        if hits:
            found[page.relative_to(site).as_posix()] = len(hits)
    assert not found, f"literal reST roles in the built pages: {found}"
    reference = (site / "api" / "outputs" / "index.html").read_text(encoding="utf-8")
    assert 'href="../holoforce/#holoforce.exceptions.DivergenceError"' in reference, (
        "a role naming a documented class (:class:`~holoforce.exceptions.DivergenceError` in "
        "holoforce.outputs.run) should become a link to its entry"
    )


def test_the_public_api_page_documents_the_names_users_import(site):
    ids = page_ids(site, "api/public.md")
    assert ids is not None, "docs/api/public.md was not built"
    names = ("Robot", "load_constraint", "UncertainConstraint", "load_scenario", "Scenario",
             "run", "RunResult", "simulate", "Log")  # fmt: skip
    wanted = {f"holoforce.{n}" for n in names} | {
        "holoforce.control.make_controller", "holoforce.control.Controller",
        "holoforce.control.Measurement", "holoforce.Robot.load",
    }  # fmt: skip
    missing = sorted(wanted - ids)
    assert not missing, f"the public API page lacks {missing}"


def test_the_readme_says_how_to_build_a_wheel_and_the_build_needs_are_declared():
    """`pip wheel .` in a fresh venv needs the build requirements in pyproject.toml; with
    --no-build-isolation in the make venv it needs wheel there (bdist_wheel)."""
    import tomllib

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "pip wheel --no-deps -w dist ." in readme
    requires = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))[
        "build-system"
    ]["requires"]
    names = {re.split(r"[<>=!~ ;\[]", r, maxsplit=1)[0] for r in requires}
    assert {"setuptools", "wheel", "pybind11", "cmeel-eigen", "pin"} <= names
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    venv = makefile[makefile.index("-m venv") :].split("\n\n", 1)[0]
    assert "setuptools" in venv and "wheel" in venv, venv
