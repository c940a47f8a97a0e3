"""``python -m modelgen``: the command line (:mod:`modelgen.cli`)."""

import sys

from modelgen.cli import main

sys.exit(main())
