import sys

from quietsky.cli import main

sys.exit(main())
