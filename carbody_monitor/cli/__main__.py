"""``python -m carbody_monitor.cli``: the carbody-monitor command."""

import sys

from carbody_monitor.cli import main

sys.exit(main())
