"""What the book and ``goalmap report`` say of the results: the paper's claims judged
(:mod:`~goalmap.report.claims`), the reproduction report and ``results/summary.json``
(:mod:`~goalmap.report.report`) and the cells the experiment chapters share
(:mod:`~goalmap.report.chapter`)."""
