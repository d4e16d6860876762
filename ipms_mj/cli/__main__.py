"""``python -m ipms_mj.cli``: the console script, signals handled as `ipms_mj.entry` does."""

import sys

from ipms_mj.entry import main

sys.exit(main())
