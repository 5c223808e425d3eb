"""The widget manager's scripts on the pages that show widgets, and only there (the book's build,
``_config.yml``: ``sphinx.local_extensions``).

A chapter that displays ipywidgets (Chapters 7 and 11) carries their state in the page (myst-nb writes
it as a ``<script type="application/vnd.jupyter.widget-state+json">``), and the page draws them with
require.js and the ipywidgets HTML manager (``embed-amd.js``, 3.6 MB, fetched by
``scripts/fetch_widget_js.sh``). Registered for every page, a reader's browser would fetch and parse
those 3.7 MB on every chapter, though only two show a widget. This extension adds the two scripts to
a page whose state myst-nb registered, in the order the book's page script needs: require.js, then
``amd-page.js`` (``html_js_files``, priority 800: it configures require.js and gives the widget
manager a MathJax 2 Hub), then the widget manager.
"""

from __future__ import annotations

from typing import Any

WIDGET_STATE = "application/vnd.jupyter.widget-state+json"
#: (file under ``_static``, Sphinx priority): around ``amd-page.js``'s 800 (``html_js_files``).
SCRIPTS = (("vendor/require.js", 790), ("vendor/html-manager/embed-amd.js", 810))


def has_widgets(script_files: list[Any]) -> bool:
    """Whether the page's scripts include the widget state myst-nb registers for it."""
    return any(getattr(js, "attributes", {}).get("type") == WIDGET_STATE for js in script_files)


def add_widget_scripts(app: Any, pagename: str, templatename: str, context: dict, doctree: Any) -> None:
    if has_widgets(context.get("script_files", [])):
        for filename, priority in SCRIPTS:
            app.add_js_file(filename, priority=priority)


def setup(app: Any) -> dict[str, Any]:
    # after myst-nb's own handler (priority 500), which registers the page's widget state
    app.connect("html-page-context", add_widget_scripts, priority=600)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
