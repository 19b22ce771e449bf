"""``python -m evoimrl``: the same as the ``evoimrl`` command."""

import sys

from evoimrl.cli import main

sys.exit(main())
