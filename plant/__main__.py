"""``python -m plant`` entry point."""
import sys

from plant.cli import main

sys.exit(main())
