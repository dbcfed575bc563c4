"""``python -m anavi.cli``: the ``anavi`` command."""

import sys

from anavi.cli import main

sys.exit(main())
