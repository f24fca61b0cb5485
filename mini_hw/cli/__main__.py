"""``python -m mini_hw.cli`` is the same as the ``mini`` command."""

import sys

from mini_hw.cli import main

sys.exit(main())
