"""``python -m sphpetsc``: the same command line as ``sphpetsc``."""
import sys

from sphpetsc.cli import main

sys.exit(main())
