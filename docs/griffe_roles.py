"""A griffe extension for the API pages: sebic's docstrings cite objects with Sphinx roles
(``:class:`~sebic.model.Leg` ``, ``:func:`reward_terms` ``). Markdown has no roles, so each one
becomes plain inline code (``~`` keeps the last component, as in Sphinx)."""

from __future__ import annotations

import re
from typing import Any

import griffe

_ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|data|attr|exc|obj):`(~?)([^`]+)`")


def _plain(match: re.Match[str]) -> str:
    target = match.group(2).strip()
    if match.group(1):
        target = target.rsplit(".", 1)[-1]
    return f"`{target}`"


class SphinxRolesToCode(griffe.Extension):
    """Rewrite ``:role:`target` `` into `` `target` `` in every docstring before it is parsed."""

    def on_instance(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is not None:
            obj.docstring.value = _ROLE.sub(_plain, obj.docstring.value)
