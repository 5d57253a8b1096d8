import sys

from jaxto.cli import main

sys.exit(main())
