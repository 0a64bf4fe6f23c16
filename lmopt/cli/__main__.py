"""``python -m lmopt.cli``: the same as the ``lmopt`` command."""

from lmopt.cli.main import main

main()
