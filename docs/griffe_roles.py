"""Griffe extension: the docstrings' reST roles become cross-references of the API reference.

The package's docstrings are Google style with Sphinx's inline roles (``:class:`Robot```,
``:meth:`~holoforce.robot.Robot.load```, ``:func:``, ``:mod:``, ``:data:``, ``:attr:``,
``:exc:``, ``:obj:``), which mkdocstrings' Markdown would print literally. When griffe has
loaded the package, this extension rewrites each role in every docstring into an optional
autorefs cross-reference: a link to the object's entry when the reference documents it, its
name in code otherwise (a role that names something outside the reference, numpy say). The
target is resolved in the docstring's own scope (a bare ``Robot`` in ``holoforce.robot.robot``
is ``holoforce.robot.robot.Robot``), and re-exports are followed to where the object is
documented. ``~`` shows the last component only, as in Sphinx.

Why an extension rather than editing the docstrings: rfc/0016-documentation.md.
"""

from __future__ import annotations

import html
import re
from typing import Any

from griffe import Extension, Object

#: A role: ``:kind:`target``` or ``:kind:`~target``` or ``:kind:`title <target>```.
ROLE = re.compile(
    r":(?:py:)?(?P<kind>class|meth|func|mod|data|attr|exc|obj|const|type):`(?P<text>[^`]+)`"
)


def rewrite(docstring: str, resolve) -> str:
    """``docstring`` with each role replaced by an optional autorefs cross-reference.

    ``resolve(name)`` returns the full path of ``name`` (or ``name`` itself when unknown).
    """

    def one(match: re.Match) -> str:
        text = match["text"].strip()
        titled = re.fullmatch(r"(?P<title>.+?)\s*<(?P<target>[^>]+)>", text)
        if titled:
            title, target = titled["title"], titled["target"]
        else:
            target = text.lstrip("~")
            title = target.rsplit(".", 1)[-1] if text.startswith("~") else target
        target = target.removesuffix("()")
        identifier = resolve(target)
        return (
            f'<autoref identifier="{html.escape(identifier)}" optional>'
            f"<code>{html.escape(title)}</code></autoref>"
        )

    return ROLE.sub(one, docstring)


class RolesToReferences(Extension):
    """Rewrite the reST roles of every docstring of a loaded package (see the module)."""

    def on_package(self, *, pkg: Object, loader: Any, **kwargs: Any) -> None:
        collection = loader.modules_collection
        for obj in _objects(pkg):
            if obj.docstring is not None and ":" in obj.docstring.value:
                obj.docstring.value = rewrite(
                    obj.docstring.value, lambda name, o=obj: _resolve(name, o, collection)
                )


def _objects(obj: Object):
    """``obj`` and every object it defines (not the names it imports)."""
    yield obj
    for member in obj.members.values():
        if not member.is_alias:
            yield from _objects(member)


def _resolve(name: str, obj: Object, collection: Any) -> str:
    """The documented path of ``name`` as written in ``obj``'s docstring; ``name`` if unknown."""
    head, _, rest = name.partition(".")
    scope = obj if obj.is_class or obj.is_module else obj.parent
    path = name
    try:
        path = scope.resolve(head) + (f".{rest}" if rest else "")
    except Exception:  # a name outside the package (numpy, pinocchio): leave it
        if scope.is_class and scope.parent is not None:
            try:
                path = scope.parent.resolve(head) + (f".{rest}" if rest else "")
            except Exception:
                path = name
    try:
        return collection[path].canonical_path
    except Exception:
        return path
