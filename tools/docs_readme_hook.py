"""mkdocs hook: the home page is the README (one source of truth).

``docs/index.md`` holds only the marker ``<!-- README -->``; this hook replaces it with the
repository's README.md and rewrites the README's links into ``docs/`` and the repository so
that they resolve inside the site.
"""

from __future__ import annotations

import os
import re

MARKER = "<!-- README -->"


def on_page_markdown(markdown, page, config, files):
    if MARKER not in markdown:
        return markdown
    root = os.path.dirname(os.path.abspath(config["config_file_path"]))
    with open(os.path.join(root, "README.md"), encoding="utf-8") as fh:
        readme = fh.read()
    # links into docs/ become site links; other repository files are shown as code paths
    readme = re.sub(r"\]\(docs/([^)]+)\)", r"](\1)", readme)
    readme = re.sub(r"\[([^\]]+)\]\((?!https?://|#)([^)]+)\)", r"\1 (`\2` in the repository)", readme)
    return markdown.replace(MARKER, readme)
