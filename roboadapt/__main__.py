"""``python -m roboadapt`` is the ``roboadapt`` command."""
from roboadapt.runtime.cli import main

raise SystemExit(main())
