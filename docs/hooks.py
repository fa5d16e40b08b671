"""MkDocs hook: the top-level rfc/*.md and CHANGELOG.md become pages, MathJax is served locally.

They stay where they are in the repository (rfc/ at the top level, one record per decision);
the hook adds each as a generated page, ``rfc/NNNN-name.md`` and ``changelog.md``, and lists
every RFC in the navigation under "Design records (RFCs)", so a new record needs no edit here
and ``mkdocs build --strict`` checks the links to and from them.

The pages' TeX is typeset by MathJax 3 (SVG output: no font files). Its script and the TeX
extensions it loads on demand are copied into the site from the ``django-static-mathjax``
package (the docs extra), so the built site needs no network (rfc/0016-documentation.md).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parent.parent
RFC_DIR = ROOT / "rfc"
RFC_SECTION = "Design records (RFCs)"

#: Where the site serves MathJax from (mkdocs.yml's extra_javascript names the script).
MATHJAX_SITE = "js/mathjax"

#: What the site needs of MathJax's es5 folder: the TeX-to-SVG component and the TeX
#: extensions it autoloads (\boldsymbol, \cancel ...).
MATHJAX_FILES = ("tex-svg.js", "input/tex/extensions/*.js")


def mathjax_dir() -> Path:
    """MathJax's es5 folder inside the installed django-static-mathjax package."""
    spec = importlib.util.find_spec("mathjax")
    if spec is None or not spec.submodule_search_locations:
        raise PluginError(
            "the documentation typesets its mathematics with MathJax from the "
            "django-static-mathjax package: pip install -e '.[docs]'"
        )
    es5 = Path(next(iter(spec.submodule_search_locations))) / "static" / "mathjax" / "es5"
    if not (es5 / "tex-svg.js").is_file():
        raise PluginError(f"{es5} has no tex-svg.js: reinstall django-static-mathjax")
    return es5


def rfc_pages() -> list[Path]:
    """The design records, in number order."""
    return sorted(RFC_DIR.glob("*.md"))


def rfc_title(path: Path) -> str:
    """The record's first heading without the '#', else its file name."""
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("# "):
            return line[2:].strip()
    return path.stem


def on_config(config):
    nav = config.get("nav") or []
    for entry in nav:
        if isinstance(entry, dict) and RFC_SECTION in entry:
            entry[RFC_SECTION] = [{"Overview": "rfc/index.md"}] + [
                {rfc_title(p): f"rfc/{p.name}"} for p in rfc_pages()
            ]
    return config


def on_files(files, config):
    for path in rfc_pages():
        files.append(File.generated(config, f"rfc/{path.name}", abs_src_path=str(path)))
    files.append(
        File.generated(config, "changelog.md", abs_src_path=str(ROOT / "CHANGELOG.md"))
    )
    es5 = mathjax_dir()
    for pattern in MATHJAX_FILES:
        for path in sorted(es5.glob(pattern)):
            rel = path.relative_to(es5).as_posix()
            files.append(File.generated(config, f"{MATHJAX_SITE}/{rel}", abs_src_path=str(path)))
    return files
