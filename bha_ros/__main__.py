import sys

from bha_ros.cli import main

sys.exit(main())
