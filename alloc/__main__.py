"""``python -m alloc``: the same as the ``alloc`` command."""

import sys

from .cli import main

sys.exit(main())
