"""Time the DCM walking planner (``exowalk bench --only planning`` prints the same)."""

import json
import sys

from exowalk.bench.planning import run

if __name__ == "__main__":
    print(json.dumps(run(quick="--quick" in sys.argv), indent=2))
