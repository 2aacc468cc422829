import sys

from archwalk.cli import main

sys.exit(main())
