"""Session-wide settings of the test suite.

Commands that tests run as subprocesses through their console scripts must not
start resident servers that outlive the run (`cli/resident.py`); the tests of the
server switch it on for themselves.
"""

import os

os.environ["CAPSULE_ELASTOMETRY_SERVER"] = "0"
