"""``python -m hertzflow ...``: the same as the ``hertzflow`` command."""
import sys

from .cli import main

sys.exit(main())
