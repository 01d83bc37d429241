"""`python -m houston.server.cli`: the `houston` command (how the benches and tests start nodes)."""

import os
import signal
import sys

if __name__ == "__main__":
    # Ctrl-C while the modules below load (seconds on a busy machine) ends quietly: nothing runs yet.
    signal.signal(signal.SIGINT, lambda *_: os._exit(130))

    from houston.server.cli import main

    sys.exit(main())
