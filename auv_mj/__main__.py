"""``python -m auv_mj ...``: the ``auv-mj`` command line (`auv_mj.cli.main`)."""

import sys

from auv_mj.cli import main

sys.exit(main())
