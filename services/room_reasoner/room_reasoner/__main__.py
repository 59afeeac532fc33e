"""`python -m room_reasoner [serve] [options]`."""

from room_reasoner.cli import main

raise SystemExit(main())
