"""Data shipped with alloc: plant files, aerodynamic tables, built-in sets and requirements.

Installed as the package ``alloc.data`` (see pyproject); read through
:func:`alloc.io.data_folder`.
"""
