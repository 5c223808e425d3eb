# Jupyter Book 1 configuration (jupyter-book<2). The book executes every notebook at the paper's size;
# `make test` builds it from notebooks already executed by papermill with FAST parameters.
title: "Autonomous mental development, reproduced"
author: "The amd developers"
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns:
  - ".venv*/**"
  - ".pytest_cache/**"
  - ".hypothesis/**"
  - ".git/**"
  - ".ci/**"
  - "_build/**"
  - "artifacts/**"
  - "app/**"
  - "**.ipynb_checkpoints"
  - "README.md"
  - "CONTRIBUTING.md"

execute:
  execute_notebooks: force
  timeout: 1800
  allow_errors: false
  raise_on_error: true
  stderr_output: show

bibtex_bibfiles:
  - book/references.bib

parse:
  myst_enable_extensions:
    - amsmath
    - dollarmath
    - colon_fence
    - deflist
    - substitution

html:
  favicon: "book/_static/favicon.svg"   # without one, every page's browser asks for a missing /favicon.ico
  use_repository_button: false
  use_issues_button: false
  home_page_in_navbar: true

launch_buttons:
  notebook_interface: jupyterlab

sphinx:
  # the widget manager's scripts only on the pages that show widgets (book/_ext/widget_scripts.py)
  local_extensions:
    widget_scripts: book/_ext
  config:
    bibtex_reference_style: author_year
    nb_merge_streams: true
    suppress_warnings: ["mystnb.unknown_mime_type"]
    html_show_copyright: true
    # ipywidgets drawn offline: require.js and the widget manager fetched from the npm registry
    # by scripts/fetch_widget_js.sh (not committed); see notebooks/07_teach_it_yourself.
    html_static_path: ["book/_static"]
    nb_ipywidgets_js: {}
    # amd-page.js (after require.js, before the widget manager, which book/_ext/widget_scripts.py
    # adds to the pages that show widgets): widget fonts found beside embed-amd.js, MathJax 2's
    # Hub.Queue for the widget manager, display equations fitted to the column. amd.css: tables,
    # code and equations that fit the content column.
    html_js_files: ["amd-page.js"]
    html_css_files: ["amd.css"]
    # The theme reads its colour mode from here; unset, every page logs "invalid theme mode".
    html_context:
      default_mode: light
    # Jupyter Book's default extensions less sphinx_thebe (plus the bibliography): the book has no
    # Thebe (no Binder; it is read offline), and with Sphinx 7.4 every inline script registered
    # after the builder started is written twice, so sphinx_thebe's `const THEBE_JS_URL` was
    # declared twice on every page (a SyntaxError in the console).
    extensions:
      - sphinx_togglebutton
      - sphinx_copybutton
      - myst_nb
      - jupyter_book
      - sphinx_comments
      - sphinx_external_toc
      - sphinx.ext.intersphinx
      - sphinx_design
      - sphinx_book_theme
      - sphinxcontrib.bibtex
      - widget_scripts  # book/_ext (local_extensions above)
      # (Jupyter Book appends sphinx_jupyterbook_latex and sphinx_multitoc_numbering itself.)
    # Equations typeset offline by the MathJax fetched beside them (relative to _static).
    mathjax_path: "vendor/mathjax/tex-chtml.js"
