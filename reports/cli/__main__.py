"""``python -m reports.cli``: the same entry point as the installed ``denoc-bench``."""

import sys

from reports.cli.main import main

sys.exit(main())
