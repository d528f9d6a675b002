"""Suite-wide set-up: every test run gets its own ROS domain, limited to this host."""
import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

# Own DDS domain per pytest process, so parallel runs (or a demo) never cross.
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

# The ROS-free libraries import from the source tree even without `source env.sh`.
for pkg in ("crane_sim", "crane_leveling"):
    path = str(REPO / pkg)
    if path not in sys.path:
        sys.path.insert(0, path)
