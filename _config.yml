title: "goalmap: from human instructions to robot policies"
author: The goalmap authors
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns: ["_build", ".venv", ".pytest_cache", "**/.pytest_cache", "**.ipynb", "**/.ipynb_checkpoints", "README.md", "results/**", "benchmarks/**", "tests/**"]

execute:
  execute_notebooks: force
  timeout: 3600
  allow_errors: false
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

repository:
  url: https://github.com/goalmap/goalmap
  path_to_book: .
  branch: main

launch_buttons:
  notebook_interface: jupyterlab
  binderhub_url: https://mybinder.org
  colab_url: https://colab.research.google.com
  thebe: true

html:
  use_repository_button: true
  use_issues_button: false
  use_edit_page_button: false

sphinx:
  config:
    bibtex_reference_style: author_year
    html_show_copyright: false
    suppress_warnings: ["mystnb.unknown_mime_type"]
    nb_merge_streams: true
    nb_render_markdown_format: myst
