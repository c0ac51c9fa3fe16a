"""Runnable studies of busopt (installed as ``busopt_studies``): each writes tables, figures and a report
into one output folder.

The repository keeps them in ``studies/``; the wheel installs that folder under the distinct name
``busopt_studies`` so that it cannot collide with another project's ``studies`` package. Each study is
registered in the ``busopt.studies`` entry-point group (``pyproject.toml``), which is how ``busopt study
NAME`` finds it: the library never imports a study. A study module provides ``SUMMARY`` (one line),
``DESCRIPTION`` (the ``--help`` text) and ``run(out_folder, fast=False, progress=None)``, and imports
cheaply (its heavy imports wait for ``run``), because the CLI reads it on every start.
"""
