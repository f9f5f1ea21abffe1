title: "goalmap: from human instructions to robot policies"
author: The goalmap authors
copyright: "2026"
only_build_toc_files: true
exclude_patterns: ["_build", ".venv", ".pytest_cache", "**/.pytest_cache", "**.ipynb", "**/.ipynb_checkpoints", "README.md", "book/_ext/**", "results/**", "benchmarks/**", "tests/**"]

# Every chapter is executed when the book is built, into a cache keyed by a hash of everything its
# outputs depend on (book/_ext/executed.py): changed inputs, fresh outputs; `make book` executes the
# chapters in parallel first, and the notebook tests leave theirs there.
execute:
  execute_notebooks: cache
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

# No repository, launch or Binder/Colab buttons: those open a notebook from a published repository in an
# environment of their own, and every chapter imports this project's library (the experiments also read
# its committed results); book/intro.md, "How to read and run this book", tells the reader so. The theme's
# download button offers each chapter's source (.md) and, by book/_ext/downloads.py, its executed .ipynb.
html:
  favicon: book/figures/favicon.png
  use_repository_button: false
  use_issues_button: false
  use_edit_page_button: false

sphinx:
  local_extensions:
    no_thebe: book/_ext  # no Thebe scripts (no live-code button; they log an error on every page)
    executed: book/_ext  # the cache of executed chapters, by a hash of their inputs
    downloads: book/_ext  # each executed chapter as an .ipynb in the page's download button
  extra_extensions:
    - sphinx-mathjax-offline  # MathJax from the book's own _static, no CDN: math renders offline
  config:
    bibtex_reference_style: author_year
    html_show_copyright: false
    html_context:
      default_mode: light  # the theme's colour mode from the first visit (no "invalid theme mode" error)
    suppress_warnings: ["mystnb.unknown_mime_type"]
    nb_merge_streams: true
    nb_render_markdown_format: myst
