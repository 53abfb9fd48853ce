#!/usr/bin/env python3
"""Run a mission (simulator, guidance, controllers, recorder). Not built yet: see the issues."""

import sys

if __name__ == "__main__":
    sys.exit("run_mission.py: the mission runner is not implemented yet (issue 'Missions'); "
             "`make test` and scripts/start_node.py work today")
