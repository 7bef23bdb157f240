"""`python -m cra_lang.cli` = `cra`."""

import sys

from cra_lang.cli.main import main

sys.exit(main())
