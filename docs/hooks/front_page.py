"""mkdocs hook: the site's front page is the repository's README.md.

README.md links into the site as ``docs/PAGE.md`` and shows ``docs/FIGURE.png``
(paths from the repository's root, which a reader of the repository follows);
on the site those pages sit beside the front page, so the ``docs/`` prefix
goes. Any other relative link of the README would point outside the site:
``mkdocs build --strict`` then fails on it, as on any broken link.
"""

from __future__ import annotations

import re
from pathlib import Path

#: A Markdown link or image target that starts with ``docs/``.
_DOCS_TARGET = re.compile(r"(\]\()docs/")


def on_page_markdown(markdown: str, page, config, files) -> str:
    """The README's text in place of ``docs/index.md``'s placeholder."""
    if page.file.src_uri != "index.md":
        return markdown
    readme = Path(config["config_file_path"]).parent / "README.md"
    return _DOCS_TARGET.sub(r"\1", readme.read_text(encoding="utf-8"))
