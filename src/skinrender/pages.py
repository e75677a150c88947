"""The static HTML both review pages share: one stylesheet, escaping, relative links.

Pages are self-contained: the style is inline, there is no script and nothing is fetched from
elsewhere; every image or video is a relative link, so a folder holding the page and the renders
can be copied or served as it is. Every string that comes from input (labels, settings, warnings,
file names) goes through :func:`text` or :func:`link`.
"""

from __future__ import annotations

import html
import os
from pathlib import Path
from urllib.parse import quote

from skinrender.atomic import write_file

__all__ = ["document", "link", "text", "write_page"]

STYLE = """
:root { color-scheme: dark; --fg: #e6e6e6; --dim: #9a9a9a; --card: #262626; --warn: #f0c040; --bad: #ff6b6b; }
body { margin: 0; padding: 1.5rem; background: #181818; color: var(--fg); font: 14px/1.4 system-ui, sans-serif; }
h1 { font-size: 1.4rem; margin: 0 0 .3rem; } h2 { font-size: 1rem; margin: .5rem 0 .2rem; overflow-wrap: anywhere; }
a { color: #8ab4f8; } p { margin: .2rem 0; } .dim { color: var(--dim); }
.grid { display: grid; gap: 1rem; grid-template-columns: repeat(auto-fill, minmax(max(var(--thumb, 256px), 220px), 1fr)); margin-top: 1rem; }
.card { background: var(--card); border-radius: 6px; padding: .6rem; min-width: 0; }
.card.failed { outline: 2px solid var(--bad); }
.preview { display: block; width: 100%; height: auto; aspect-ratio: var(--aspect, 16 / 9); object-fit: contain;
  background: #1c1c1c; image-rendering: pixelated; }
.missing { display: grid; place-items: center; color: var(--bad); }
.note { color: var(--warn); }
.warnings { color: var(--warn); padding-left: 1.1rem; margin: .3rem 0; } .error { color: var(--bad); white-space: pre-wrap; }
table { border-collapse: collapse; font-size: 12px; width: 100%; } td { padding: 1px 4px; vertical-align: top; }
td:first-child { color: var(--dim); white-space: nowrap; } td:last-child { overflow-wrap: anywhere; }
pre { white-space: pre-wrap; overflow-wrap: anywhere; background: #111; padding: .5rem; border-radius: 4px; }
.side-by-side { display: grid; grid-template-columns: repeat(3, minmax(0, 1fr)); gap: .6rem; }
figure { margin: 0; } figcaption { color: var(--dim); text-align: center; }
"""


def text(value: object) -> str:
    """``value`` as HTML text, safe inside elements and quoted attributes.

    A file name that is not valid UTF-8 (kept by Python as surrogates) shows U+FFFD where its bad
    bytes are, rather than making the page unwritable.
    """
    shown = str(value).encode("utf-8", "surrogateescape").decode("utf-8", "replace")
    return html.escape(shown, quote=True)


def link(target: str | Path, page_folder: str | Path) -> str:
    """A relative URL from a page in ``page_folder`` to the file ``target``, escaped for an attribute.

    The name's bytes are percent-encoded as they are on disk, so any file name can be linked.
    """
    relative = os.path.relpath(os.path.abspath(target), os.path.abspath(page_folder))
    return text(quote(Path(relative).as_posix(), errors="surrogateescape"))


def document(title: str, body: str, generator: str | None = None) -> str:
    """A complete page: ``title`` is escaped here, ``body`` must already be HTML; ``generator``, the
    content of the head's generator meta tag, comes before the title (a gallery's mark)."""
    meta = "" if generator is None else f'<meta name="generator" content="{text(generator)}">\n'
    return (
        '<!doctype html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f'{meta}<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<title>{text(title)}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n{body}\n</body>\n</html>\n"
    )


def write_page(path: Path, title: str, body: str) -> Path:
    """Write the page :func:`document` makes to ``path``, atomically, over the page it replaces (its
    caller has already applied the existing-output policy to its folder)."""
    write_file(path, document(title, body).encode("utf-8"), existing="overwrite")
    return path
