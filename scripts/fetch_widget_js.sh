#!/usr/bin/env bash
# Fetch the JavaScript the static HTML book needs to work without a network at reading time
# (NOTES §8): require.js and @jupyter-widgets/html-manager's embed-amd.js (with the fonts it loads
# from its own folder) to draw the ipywidgets, and MathJax 3 to typeset the equations, taken from the
# npm registry with `npm pack` into book/_static/vendor/.
# That folder is not committed; the Makefile calls this script before building the book.
# Usage: scripts/fetch_widget_js.sh [DEST]   (default: book/_static/vendor; a second run is a no-op)
set -euo pipefail

HTML_MANAGER_VERSION="1.0.15"   # the html-manager of ipywidgets 8 (widget protocol 2)
REQUIREJS_VERSION="2.3.8"
MATHJAX_VERSION="3.2.2"

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
dest="${1:-$root/book/_static/vendor}"
stamp="html-manager@$HTML_MANAGER_VERSION requirejs@$REQUIREJS_VERSION mathjax@$MATHJAX_VERSION"

if [[ -f "$dest/VERSIONS" && "$(cat "$dest/VERSIONS")" == "$stamp" \
      && -s "$dest/require.js" && -s "$dest/html-manager/embed-amd.js" \
      && -s "$dest/mathjax/tex-chtml.js" ]]; then
    exit 0   # already there: quiet
fi
command -v npm >/dev/null || { echo "fetch_widget_js: npm is needed (apt-get install -y npm)" >&2; exit 1; }
echo "fetch_widget_js: fetching $stamp from the npm registry (about 10 MB) ..."

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
if ! (cd "$work" && npm pack --silent "@jupyter-widgets/html-manager@$HTML_MANAGER_VERSION" \
        "requirejs@$REQUIREJS_VERSION" "mathjax@$MATHJAX_VERSION" >/dev/null 2>"$work/npm.log"); then
    echo "fetch_widget_js: could not download $stamp from the npm registry (offline?)." >&2
    echo "fetch_widget_js: npm said: $(tail -n 3 "$work/npm.log" | tr '\n' ' ')" >&2
    echo "fetch_widget_js: the book's widgets and equations need $dest; run 'make widget-js' again" \
         "with a network, or copy that folder from a machine that has it." >&2
    exit 1
fi
mkdir -p "$work/hm" "$work/rq" "$work/mj"
tar -xzf "$work/jupyter-widgets-html-manager-$HTML_MANAGER_VERSION.tgz" -C "$work/hm"
tar -xzf "$work/requirejs-$REQUIREJS_VERSION.tgz" -C "$work/rq"
tar -xzf "$work/mathjax-$MATHJAX_VERSION.tgz" -C "$work/mj"

rm -rf "$dest/html-manager"
mkdir -p "$dest/html-manager"
cp "$work/rq/package/require.js" "$dest/require.js"
cp "$work/hm/package/dist/embed-amd.js" "$dest/html-manager/"
# The fonts (Font Awesome, Lato) that embed-amd.js loads relative to its own URL.
find "$work/hm/package/dist" -maxdepth 1 -type f \
     \( -name '*.woff' -o -name '*.woff2' -o -name '*.ttf' -o -name '*.eot' -o -name '*.svg' \) \
     -exec cp {} "$dest/html-manager/" \;
cp "$work/hm/package/LICENSE"* "$dest/html-manager/" 2>/dev/null || true
cp "$work/rq/package/README.md" "$dest/require.README.md"
# MathJax's combined TeX + CHTML component and what it loads on demand (fonts, TeX extensions).
rm -rf "$dest/mathjax"
cp -r "$work/mj/package/es5" "$dest/mathjax"
cp "$work/mj/package/LICENSE" "$dest/mathjax/"
echo "$stamp" > "$dest/VERSIONS"
echo "fetch_widget_js: $stamp -> $dest"
