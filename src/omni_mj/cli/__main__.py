"""``python -m omni_mj.cli``: the same as the ``omni-mj`` command."""

import sys

from omni_mj.cli import main

sys.exit(main())
