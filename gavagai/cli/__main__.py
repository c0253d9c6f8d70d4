import sys

from gavagai.cli import main

sys.exit(main())
