"""One pipeline function per command, below the CLI.

Each module here does what one ``envtool`` command does, from paths to files
written and a report returned: ``envtool.cli`` only parses options, calls the
pipeline and prints its report, and the public API (``envtool.convert``,
``envtool.check``, ...) is the same function. Every report has ``as_dict()``,
which is exactly what the command's ``--json`` prints.
"""
