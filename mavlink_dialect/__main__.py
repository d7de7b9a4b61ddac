"""``python -m mavlink_dialect install [DIR]``: see :mod:`mavlink_dialect.install`."""

import sys

from mavlink_dialect.install import main

sys.exit(main())
