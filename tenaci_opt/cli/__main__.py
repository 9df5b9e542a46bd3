"""`python -m tenaci_opt.cli`: the command line, as `tenaci-opt` runs it."""

import sys

from . import main

if __name__ == "__main__":
    sys.exit(main())
