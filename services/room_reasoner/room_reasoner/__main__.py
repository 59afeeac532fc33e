"""`python -m room_reasoner [serve] [options]`."""

from room_reasoner.launch.cli import main

raise SystemExit(main())
