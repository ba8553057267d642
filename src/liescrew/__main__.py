import sys

from liescrew.cli import main

sys.exit(main())
