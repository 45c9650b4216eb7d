"""JavaScript data files: a JSON payload assigned to a global, for pages opened from ``file://``.

A page opened from ``file://`` cannot fetch JSON, but it can load a script; the website's
search index and player data and the release's ``release.js`` are such scripts.
"""

from __future__ import annotations

import json


def as_script(variable: str, payload: object) -> str:
    """A JavaScript file assigning ``payload`` (as JSON) to ``window[variable]``.

    ``<`` is escaped so the text is also safe inside an inline ``<script>``; keys are sorted.
    """
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    text = text.replace("<", "\\u003c").replace("\u2028", "\\u2028").replace("\u2029", "\\u2029")
    return f"window.{variable} = {text};\n"
