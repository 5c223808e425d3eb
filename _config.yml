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
  use_repository_button: false
  use_issues_button: false
  home_page_in_navbar: true

launch_buttons:
  notebook_interface: jupyterlab

sphinx:
  config:
    bibtex_reference_style: author_year
    nb_merge_streams: true
    suppress_warnings: ["mystnb.unknown_mime_type"]
    html_show_copyright: true
    # ipywidgets drawn offline: require.js and the widget manager fetched from the npm registry
    # by scripts/fetch_widget_js.sh (not committed); see notebooks/07_teach_it_yourself.
    html_static_path: ["book/_static"]
    nb_ipywidgets_js: {}
    html_js_files: ["vendor/require.js", "vendor/html-manager/embed-amd.js"]
    # Equations typeset offline by the MathJax fetched beside them (relative to _static).
    mathjax_path: "vendor/mathjax/tex-chtml.js"
