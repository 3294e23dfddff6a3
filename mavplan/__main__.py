import sys

from mavplan.cli import main

sys.exit(main())
