"""The project's Python tools' shared code, imported by the thin commands
under deploy/ (study/, bench/, soak/ and run_local.py), never copied:

    paths     the repository, the build and its binaries
    methods   the methods and scenarios, their order, labels and colours
    runs      run folders: their names, CSVs, traces and the services' summary.json
    stats     paired intervals, the verdict rule, curves' means and bands
    study     a study's run folders read as one (deploy/study/experiments.py)
    tables    Markdown tables
    browser   a headless chromium (the live view's cost, the page test)
    launcher  the local deployment's processes (run_local.py, the fault soak)

A command finds this package with one line before its imports:
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
(run_local.py, in deploy/ itself, needs no "..").
"""
